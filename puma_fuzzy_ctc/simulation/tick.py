"""
The control tick as a caller gives it: its length ``dt`` and the RK4 ``substeps`` in it.

One check for every entry point that integrates the arm (`simulate`, the plant's `Plant`,
the comparison's settings), so that a bad value reads the same wherever it is given: a
one-line `UserError` naming the value and what it must be, never numba's error from deep
inside a kernel or a silently truncated ``int(2.5)``.
"""

import math
import numbers

from puma_fuzzy_ctc.errors import UserError

__all__ = ['check_tick']


def check_tick(dt, substeps, prefix=''):
    """
    Return ``(dt, substeps)`` as a float and an int, or raise a one-line `UserError`.

    Parameters
    ----------
    dt : float
        Tick length, s: a finite number > 0.
    substeps : int
        Classical RK4 steps per tick: a whole number >= 1 (``2.0`` is accepted as 2,
        ``2.5`` is refused rather than truncated).
    prefix : str
        Put before the names in the message, e.g. ``'--'`` where they are command-line
        options.

    Raises
    ------
    UserError
        ``dt`` is not a finite positive number, or ``substeps`` not a positive integer.

    """
    if (isinstance(dt, bool) or not isinstance(dt, numbers.Real)
            or not (math.isfinite(dt) and dt > 0)):
        raise UserError(f'{prefix}dt must be > 0 (a finite tick length, s); got {dt}')
    if (isinstance(substeps, bool) or not isinstance(substeps, numbers.Real)
            or not float(substeps).is_integer() or substeps < 1):
        raise UserError(f'{prefix}substeps must be a positive integer; got {substeps}')
    return float(dt), int(substeps)
