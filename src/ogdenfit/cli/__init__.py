"""Command line: ``ogdenfit run [SCENE]``, ``ogdenfit fit``, ``ogdenfit simulate``, ...

Each subcommand lives in its own module ``ogdenfit/cli/<name>_command.py`` with two
functions, ``add_parser(subparsers)`` and ``run(args) -> int``; :data:`COMMANDS` lists them.
Options and checks that several commands share (how ``DATA`` is read, ``-v``/``-q``,
quantities, ``NAME=VALUE`` lists, never writing over an input) are in
:mod:`ogdenfit.cli.options`. The science is imported only when a command runs.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import re
import sys
from typing import Any

#: subcommand modules, in help order
COMMANDS = ("run", "fit", "sample", "simulate", "graph", "report", "export", "compile")

#: an argument that starts with '-' and then a digit (or '.' and a digit) is a value, never an
#: option: ``--c -0.15,0,0``, ``--steps -1e-8:6e5``, ``--rate -1e-9`` (argparse itself takes
#: only plain numbers such as ``-1`` or ``-0.5`` as values)
NEGATIVE_VALUE = re.compile(r"^-\.?\d")


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` that reads ``-0.15,0,0`` and ``-1e-8:6e5`` as values.

    argparse treats an argument that starts with ``-`` as an option unless it is a plain
    negative number (its ``_negative_number_matcher``). Every ``ogdenfit`` parser (the
    subcommands' parsers are made with the same class) widens that pattern to
    :data:`NEGATIVE_VALUE`: no ogdenfit option starts with ``-`` and a digit, so such an
    argument is always the value of the option before it. ``--c=-0.15,0,0`` works as well.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE


def _version() -> str:
    from ogdenfit._version import __version__

    return f"ogdenfit {__version__}"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ogdenfit`` command."""
    parser = Parser(
        prog="ogdenfit",
        description="Calibrate hyperelastic chambers and simulate chains of them.",
    )
    parser.add_argument("--version", action="version", version=_version())
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors")
    parser.add_argument(
        "--import",
        dest="imports",
        action="append",
        default=[],
        metavar="FILE.py",
        help="run this Python file first, so that the laws it registers with "
        "of.register_law are known to the command (repeatable)",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"ogdenfit.cli.{name}_command")
        except ModuleNotFoundError as exc:
            if exc.name != f"ogdenfit.cli.{name}_command":
                raise
            continue
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ogdenfit`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    level = logging.ERROR if args.quiet else logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        try:
            if args.imports:  # laws registered by the user's files
                from ogdenfit.laws.law_files import run_law_files

                run_law_files(args.imports)
            status = int(args.func(args))
        except (ValueError, FileNotFoundError) as exc:
            from ogdenfit.cli.options import loader_hint  # the library's advice, as options

            print(f"ogdenfit {args.command}: error: {loader_hint(str(exc))}", file=sys.stderr)
            status = 2
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return status
    except BrokenPipeError:
        return _broken_pipe()


def _broken_pipe() -> int:
    """Silence stdout after ``EPIPE`` (no traceback, no "Exception ignored" at exit)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (AttributeError, OSError, ValueError):  # stdout without a descriptor (tests)
        pass
    from ogdenfit.cli.exit_status import BROKEN_PIPE

    return BROKEN_PIPE  # 128 + SIGPIPE, as a shell reports ``yes | head``


if __name__ == "__main__":
    sys.exit(main())
