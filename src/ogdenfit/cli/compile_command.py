"""``ogdenfit compile``: build the simulator's kernels ahead of time.

A new process then runs its first simulation without importing numba (about 0.05 s instead
of 0.4-1.2 s). The module is built for this installation, this Python and this CPU, checked
against numba's own kernels (the same numbers, bit for bit) and kept in ogdenfit's cache
folder; an upgrade or an edit of the kernels' source makes a new one. Without this command
the first process that compiles a kernel with numba builds it in the background, where a C
compiler and Python's headers are found. ``OGDENFIT_AOT=0`` turns the modules off::

    ogdenfit compile             # build (20-40 s), or say that it is built
    ogdenfit compile --status    # what is built, where, and whether it can be built here
    ogdenfit compile --force     # build again

When another process is building them (the background build), it waits for that build.
Exit status: 0 built (or already built; or --status), 1 it cannot be built here or the
build failed (the message says why; the simulator then keeps using numba's kernels).
"""

from __future__ import annotations

import argparse
import json
import logging
import os

from ogdenfit.cli.options import add_logging_flags, configure_logging, plain

#: how long ``ogdenfit compile`` waits for a build another process is running, s
WAIT = 600.0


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
    word = "built" if status["built"] else "damaged" if status.get("damaged") else "not built"
    print(f"ahead-of-time kernels: {word}")
    print(f"  module: {status['module']}")
    if status["built"]:
        print(f"  built {status.get('built_at')} in {status.get('build_seconds')} s")
        print(f"  kernels: {len(status.get('kernels', []))}")
    elif status.get("damaged"):
        print("  the file does not match its manifest: 'ogdenfit compile' builds it again")
    if status.get("building"):
        print(f"  being built now by process {status['building']}")
    if status.get("last_failure"):
        print(f"  the last build failed: {status['last_failure']}")
    print(f"  can build here: {'yes' if status['compiler'] == 'found' else status['compiler']}")
    if not status["enabled"]:
        print(f"  off: {aot.ENV}={os.environ.get(aot.ENV)} (numba's kernels run)")
    return 0


def run(args: argparse.Namespace) -> int:
    """Build, or report (``--status``); returns the exit status."""
    configure_logging(args)
    if args.json and not args.status:
        raise ValueError("--json goes with --status")
    if args.force and args.status:
        raise ValueError("--force builds; --status only reports: give one of them")
    if not getattr(args, "quiet", False):  # the build's steps, as it goes (20-40 s)
        logging.getLogger("ogdenfit.integrate.aot_build").setLevel(logging.INFO)
    if args.status:
        return _print_status(args.json)
    from ogdenfit.integrate import aot
    from ogdenfit.integrate.aot_build import BuildError, build

    try:
        report = build(force=args.force, wait=WAIT)
    except BuildError as exc:
        print(f"ogdenfit compile: {exc}")
        return 1
    if report is None:
        print(
            f"ogdenfit compile: process {aot.lock_holder()} is still building the kernels after "
            f"{WAIT:.0f} s; try again later"
        )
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
