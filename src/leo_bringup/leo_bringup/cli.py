"""``leo``: the one command-line entry point (``scripts/leo <verb> --help``).

Each verb lives in its own module of :mod:`leo_bringup.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``handler`` to a function taking the
parsed arguments and returning an exit status. This module only dispatches and turns errors
into the project's contract: bad input prints one line on stderr naming the field and the
allowed range and exits 2; a run failure exits 1.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from leo_dynamics.validation import InputError

from . import commands

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2


class RunFailure(RuntimeError):
    """A run that started but could not finish (exit status 1)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's default prints usage over several lines
        sys.stderr.write(f'{self.prog}: {message}\n')
        sys.exit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    """The full parser, every verb registered from :mod:`leo_bringup.commands`."""
    parser = _Parser(
        prog='leo',
        description='Leonardo-BRDF formation simulator. Units at the command line: km, km/s, '
                    's, deg. --json reads a request (or a list of requests) on stdin and '
                    'answers JSON on stdout.')
    sub = parser.add_subparsers(dest='verb', metavar='VERB', parser_class=_Parser)
    sub.required = True
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith('_'):
            continue
        module = importlib.import_module(f'{commands.__name__}.{info.name}')
        module.register(sub)
    return parser


#: Exit status when the reader of stdout went away (``leo bag info BAG | head``): what a
#: process killed by SIGPIPE reports to a shell (128 + 13), and nothing is printed.
EXIT_BROKEN_PIPE = 141


def _one_line(text: str) -> str:
    return ' '.join(str(text).split())


def _silence_stdout() -> None:
    # Python flushes stdout again at exit; point it at /dev/null so that flush cannot fail.
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass   # an in-memory stdout (tests)


def main(argv=None) -> int:
    """Run the CLI; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    # Before any rclpy.init of this process (and inherited by the processes it starts).
    from leo_dynamics.nodes import use_fastdds_profiles
    use_fastdds_profiles()
    # Messages name the verb as typed: `leo bag play: ...`, not `leo bag: ...`.
    name = ' '.join(['leo', args.verb] + ([args.bag_verb] if getattr(args, 'bag_verb', None)
                                          else []))
    try:
        return int(args.handler(args) or EXIT_OK)
    except InputError as err:
        sys.stderr.write(f'{name}: {_one_line(err)}\n')
        return EXIT_BAD_INPUT
    except RunFailure as err:
        sys.stderr.write(f'{name}: run failed: {_one_line(err)}\n')
        return EXIT_FAILURE
    except KeyboardInterrupt:
        sys.stderr.write(f'{name}: interrupted\n')
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as err:
        # A file system failure while writing (a full disk, a file removed underneath): the
        # run could not finish; one line, exit 1.
        where = f'{err.filename}: ' if getattr(err, 'filename', None) else ''
        sys.stderr.write(f'{name}: {where}{err.strerror or _one_line(err)}\n')
        return EXIT_FAILURE


if __name__ == '__main__':
    # ``python -m leo_bringup.cli`` (scripts/leo) runs this file as ``__main__``, a second copy
    # of the module: dispatch through the imported ``leo_bringup.cli``, whose RunFailure is
    # the class the runner raises (caught by this copy's handler it would be a traceback).
    from leo_bringup.cli import main as _package_main
    sys.exit(_package_main())
