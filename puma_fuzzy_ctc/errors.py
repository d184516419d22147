"""
The package's exceptions: one hierarchy, raised from every layer.

`UserError` is the error a user can cause and fix (a bad argument, value, file or bag). It
subclasses `ValueError` so that callers of the library can keep catching `ValueError`; the
command line prints it as one line naming the problem and the fix, and exits 2. Every other
exception is a defect of ours and keeps its traceback.

`LaunchError` is a run of the ROS graph that could not start or finish (a node that did not
come up, a service that did not answer); the command line prints it as one line as well.

`yaml_problem` is the one wording of a YAML file that does not parse, for every loader.
"""

__all__ = ['PumaError', 'UserError', 'ConfigError', 'BagError', 'StartupError', 'LaunchError',
           'yaml_problem']


class PumaError(Exception):
    """Base class of every exception this package raises on purpose."""


class UserError(PumaError, ValueError):
    """A mistake the user can fix: printed as one line, never as a traceback."""


class ConfigError(UserError):
    """A parameter, gain, rule table or scenario value outside what it accepts."""


class BagError(UserError):
    """A bag that cannot be read: missing, not a bag, or without the required topics."""


class StartupError(UserError):
    """A node cannot start with its parameters: printed as one line, exit code 2."""


class LaunchError(PumaError, RuntimeError):
    """The ROS graph of a run could not be started, connected or stopped as asked."""


def yaml_problem(what, exc, fix='fix the YAML there'):
    """
    Return one line saying that ``what`` is not valid YAML: where, the problem, the fix.

    PyYAML's own text is several lines (context, a quoted snippet, a caret); a user needs
    the line and column, the problem and what to do, so only those are kept.

    Parameters
    ----------
    what : str
        The file as the user named it, e.g. ``"gains file 'g.yaml'"``.
    exc : yaml.YAMLError
        The parser's error. Read by attribute only (no PyYAML import here): a marked error
        has ``problem`` and ``problem_mark`` (0-based line and column), a reader error
        (a character the YAML character set excludes) only ``position``.
    fix : str
        What the user should do, appended after a semicolon.

    Returns
    -------
    str
        ``"<what> is not valid YAML at line L, column C: <problem>; <fix>"`` (1-based).

    """
    mark = getattr(exc, 'problem_mark', None) or getattr(exc, 'context_mark', None)
    position = getattr(exc, 'position', None)
    if mark is not None:
        where = f' at line {mark.line + 1}, column {mark.column + 1}'
    elif isinstance(position, int):
        where = f' at character {position + 1}'
    else:
        where = ''
    text = str(exc).strip()
    # a reader error's first line names the character ("unacceptable character #x0007: ...")
    problem = getattr(exc, 'problem', None) or (text.splitlines()[0] if text
                                                else type(exc).__name__)
    return f'{what} is not valid YAML{where}: {problem}; {fix}'
