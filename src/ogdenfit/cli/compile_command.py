"""``ogdenfit compile``: build the simulator's kernels ahead of time.

A new process then runs its first simulation without importing numba (about 0.05 s instead
of 0.4-1.2 s). The module is built for this installation, this Python and this CPU, checked
against numba's own kernels (the same numbers, bit for bit) and kept in ogdenfit's cache
folder; an upgrade or an edit of the kernels' source makes a new one. Without this command
the first process that compiles a kernel with numba builds it in the background, where a C
compiler and Python's headers are found. ``OGDENFIT_AOT=0`` turns the modules off::

    ogdenfit compile             # build (about a minute), or say that it is built
    ogdenfit compile --status    # what is built, where, and whether it can be built here
    ogdenfit compile --force     # build again

Exit status: 0 built (or already built; or --status), 1 it cannot be built here or the
build failed (the message says why; the simulator then keeps using numba's kernels).
"""

from __future__ import annotations

import argparse
import json
import logging

from ogdenfit.cli.options import add_logging_flags, configure_logging, plain


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``compile`` subcommand."""
    p = sub.add_parser(
        "compile",
        help="build the simulator's kernels ahead of time (fast first simulations)",
        description=plain(__doc__.split("\n\n", 1)[1]) if __doc__ else None,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--status", action="store_true", help="report what is built; build nothing")
    p.add_argument("--force", action="store_true", help="build again even when built")
    p.add_argument("--json", action="store_true", help="with --status: print it as JSON")
    add_logging_flags(p)
    p.set_defaults(func=run)


def _print_status(as_json: bool) -> int:
    from ogdenfit.integrate import aot

    status = aot.status()
    if as_json:
        print(json.dumps(status, indent=1))
        return 0
    print(f"ahead-of-time kernels: {'built' if status['built'] else 'not built'}")
    print(f"  module: {status['module']}")
    if status["built"]:
        print(f"  built {status.get('built_at')} in {status.get('build_seconds')} s")
        print(f"  kernels: {len(status.get('kernels', []))}")
    print(f"  can build here: {'yes' if status['compiler'] == 'found' else status['compiler']}")
    if not status["enabled"]:
        print("  off: OGDENFIT_AOT=0 (numba's kernels run)")
    return 0


def run(args: argparse.Namespace) -> int:
    """Build, or report (``--status``); returns the exit status."""
    configure_logging(args)
    if not getattr(args, "quiet", False):  # the build's steps, as it goes (about a minute)
        logging.getLogger("ogdenfit.integrate.aot_build").setLevel(logging.INFO)
    if args.status:
        return _print_status(args.json)
    from ogdenfit.integrate.aot_build import BuildError, build

    try:
        report = build(force=args.force)
    except BuildError as exc:
        print(f"ogdenfit compile: {exc}")
        return 1
    if report is None:
        print("ogdenfit compile: another process is building the kernels now; try again later")
        return 1
    if not report.kernels:
        print(f"already built: {report.path} (--force builds it again)")
        return 0
    forms = sum(report.kernels.values())
    print(
        f"built {len(report.kernels)} kernels ({forms} typed forms) in {report.seconds:.0f} s "
        f"({report.compile_seconds:.0f} s compiling), checked against numba's: {report.path}"
    )
    return 0
