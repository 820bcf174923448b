"""``ogdenfit run [SCENE]``: until the scene runner lands, the limit points of the bundled laws."""

from __future__ import annotations

import argparse

from ogdenfit import Chamber, laws


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``run`` subcommand."""
    p = sub.add_parser("run", help="run a scene (the bundled default when none is given)")
    p.add_argument("scene", nargs="?", help="scene file (TOML)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the bistable window of every bundled law's default chamber."""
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
