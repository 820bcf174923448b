"""Command line: ``ogdenfit run [SCENE]`` (scenes grow in ogdenfit.scene)."""

from __future__ import annotations

import argparse
import logging
import sys

from ogdenfit import Chamber, laws


def _run(args: argparse.Namespace) -> int:
    """Until the scene runner lands: the limit points of every bundled law's default chamber."""
    print(f"{'law':<14} {'lam_A':>9} {'p_A [kPa]':>10} {'lam_B':>9} {'p_B [kPa]':>10}")
    for name in laws.names():
        lp = Chamber(laws.get(name), r0=0.01, d0=3e-4).limit_points()
        if lp is None:
            print(f"{name:<14} monotone")
        elif lp.lam_b is None:
            print(f"{name:<14} {lp.lam_a:9.4f} {lp.p_a / 1e3:10.3f} {'-':>9} {'-':>10}")
        else:
            print(
                f"{name:<14} {lp.lam_a:9.4f} {lp.p_a / 1e3:10.3f} {lp.lam_b:9.4f} "
                f"{lp.p_b / 1e3:10.3f}"
            )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ogdenfit`` command."""
    parser = argparse.ArgumentParser(prog="ogdenfit", description=__doc__)
    parser.add_argument("-v", "--verbose", action="count", default=0)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scene (the bundled default when none is given)")
    run.add_argument("scene", nargs="?")
    run.set_defaults(func=_run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ogdenfit`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * args.verbose)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
