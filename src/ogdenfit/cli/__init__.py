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
import sys

#: subcommand modules, in help order
COMMANDS = ("run", "fit", "sample", "simulate", "graph", "report")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ogdenfit`` command."""
    parser = argparse.ArgumentParser(
        prog="ogdenfit",
        description="Calibrate hyperelastic chambers and simulate chains of them.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors")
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
        return int(args.func(args))
    except (ValueError, FileNotFoundError) as exc:
        print(f"ogdenfit {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
