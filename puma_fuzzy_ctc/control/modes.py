"""
The control modes and their integer codes (the compiled kernels' ``mode``).

`MODES` are the paper's three laws, which every comparison and study runs by default;
`LAWS` adds ``fgs``, our reading of the abstract's "FLCs at the input of the PD controller
to make the gains adaptive" (fuzzy gain-scheduled PD, control/laws.py), selectable
wherever a mode is asked for.
"""

from puma_fuzzy_ctc.errors import UserError

__all__ = ['MODES', 'LAWS', 'FUZZY_MODES', 'mode_code']

MODES = ('pd', 'flc', 'lyapunov')
#: Every law of the core: the paper's three and the fuzzy gain-scheduled PD.
LAWS = MODES + ('fgs',)
#: The modes whose outer loop is the fuzzy map (they differ only by their rule table).
FUZZY_MODES = ('flc', 'lyapunov')


def mode_code(mode):
    """Return the integer code of ``mode`` (0 pd, 1 flc, 2 lyapunov, 3 fgs)."""
    if mode not in LAWS:
        raise UserError(f'unknown mode {mode!r}; choose one of {", ".join(LAWS)}')
    return LAWS.index(mode)
