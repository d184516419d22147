"""
Subcommands of the ``puma-fuzzy-ctc`` command line, one module each.

Each module defines ``add_parser(subparsers)`` (which registers its parser and sets
``func`` to the callable that runs it) and imports heavy dependencies only inside that
callable, so ``--help`` stays fast.
"""

#: Subcommand module names, in the order ``--help`` lists them.
COMMANDS = ('run', 'compare', 'rules', 'tune', 'study', 'analyze', 'replay', 'export',
            'bench', 'load')
