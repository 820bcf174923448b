"""``ogdenfit fit DATA --law ogden3 [--out model.json]``: fit a law and print the report.

``DATA`` is a calibration file (any layout :func:`ogdenfit.load_calibration` reads) or the
name of a bundled dataset (``treloar1944``, ``synthetic_balloons``). The exit code is 0 for a
converged fit, 1 when the fit did not converge (the report says so) and 2 for bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``fit`` subcommand."""
    p = sub.add_parser(
        "fit",
        help="fit a hyperelastic law to calibration data and print the report",
        description="Least-squares calibration (lmfit) of a hyperelastic law; prints the report.",
    )
    p.add_argument("data", help="calibration file (CSV/TSV/Excel) or bundled dataset name")
    p.add_argument("--law", default="ogden3", help="law name (default ogden3; see of.laws.names())")
    p.add_argument("--out", help="write the fitted model as JSON here")
    p.add_argument(
        "--weighting",
        default="auto",
        choices=("auto", "absolute", "relative", "sigma"),
        help="residual weights (default: the data's sigma when every point has one)",
    )
    p.add_argument(
        "--branches",
        default="both",
        choices=("both", "loading", "unloading"),
        help="which branches to fit (default both)",
    )
    p.add_argument("--starts", type=int, default=10, help="local fits of the multi-start stage")
    p.add_argument("--seed", type=int, default=0, help="seed of the multi-start stage")
    p.add_argument(
        "--max-nfev", type=int, help="evaluation budget of each local fit (default: scipy's)"
    )
    p.add_argument(
        "--r0",
        help="stress-free radius of every chamber: metres or a quantity such as '12 mm' "
        "(needed to turn a radius/diameter/volume column into a stretch)",
    )
    p.add_argument(
        "--d0", help="stress-free wall thickness of every chamber: metres or e.g. '0.3 mm'"
    )
    p.add_argument("--kind", help="test kind when the file has no kind column")
    p.add_argument(
        "--drop-invalid",
        action="store_true",
        help="drop rows with empty/NaN/infinite cells or non-positive stretch (with a warning "
        "naming them) instead of stopping",
    )
    p.add_argument(
        "--duplicates",
        default="drop",
        choices=("drop", "keep", "raise"),
        help="rows identical to an earlier one: drop with a warning (default), keep, or stop",
    )
    p.add_argument("--reference", help="reference chamber (c = 0)")
    p.add_argument("--no-asymmetry", action="store_true", help="no per-chamber asymmetry factors")
    p.add_argument("--per-chamber-law", action="store_true", help="one law per chamber")
    p.add_argument(
        "--fit-scale", action="store_true", help="fit an overall scale on d0/r0 (needs stress data)"
    )
    p.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="hold a parameter fixed (repeatable), e.g. --fix alpha_1=1.3",
    )
    p.set_defaults(func=run)


def _fixed(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--fix needs NAME=VALUE; got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--fix {item!r}: {value!r} is not a number") from None
    return out


def _length(text: str | None, option: str) -> float | None:
    """``--r0``/``--d0``: a number in metres or a quantity string such as ``"12 mm"``."""
    if text is None:
        return None
    from ogdenfit.data.units import quantity_to_si

    try:
        value = float(text)
    except ValueError:
        value = quantity_to_si(text, "length", option)
    if not value > 0:
        raise ValueError(f"{option} must be > 0; got {text!r}")
    return value


def _load(
    data: str,
    kind: str | None,
    *,
    r0: float | None = None,
    d0: float | None = None,
    drop_invalid: bool = False,
    duplicates: str = "drop",
) -> object:
    """A calibration file (read with the chamber geometry, if given) or a bundled dataset."""
    from ogdenfit import datasets
    from ogdenfit.data import load_calibration
    from ogdenfit.data.table import missing_file_error

    if os.path.exists(data):
        return load_calibration(
            data, kind=kind, r0=r0, d0=d0, drop_invalid=drop_invalid, duplicates=duplicates
        )
    known = [n for n in datasets.names() if datasets.info(n).kind == "calibration"]
    if data in known:
        return datasets.load(data)
    if data in datasets.names():
        raise ValueError(
            f"bundled dataset {data!r} is a recorded trajectory, not calibration data; "
            f"calibration datasets: {', '.join(known)}"
        )
    raise FileNotFoundError(
        f"{missing_file_error(Path(data))}; nor is {data!r} a bundled calibration dataset "
        f"({', '.join(known)})"
    )


def run(args: argparse.Namespace) -> int:
    """Fit, print the report, optionally save the model; 0 converged, 1 not converged."""
    from ogdenfit.data import DataError, DataWarning
    from ogdenfit.fitting import fit

    r0 = _length(args.r0, "--r0")
    d0 = _length(args.d0, "--d0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataWarning)
        try:
            data = _load(
                args.data,
                args.kind,
                r0=r0,
                d0=d0,
                drop_invalid=args.drop_invalid,
                duplicates=args.duplicates,
            )
        except DataError as exc:  # the loader's advice, in the command's options
            raise DataError(str(exc).replace("drop_invalid=True", "--drop-invalid")) from None
    for w in caught:  # what the loader dropped, said in the command's own words
        text = str(w.message).replace("pass duplicates='keep'", "pass --duplicates keep")
        print(f"ogdenfit fit: warning: {text}", file=sys.stderr)
    if (
        args.out
        and os.path.exists(args.data)
        and Path(args.out).resolve() == Path(args.data).resolve()
    ):
        raise ValueError(f"--out {args.out!r} is the data file; refusing to overwrite the input")
    res = fit(
        args.law,
        data,
        weighting=args.weighting,
        branches=args.branches,
        starts=args.starts,
        seed=args.seed,
        r0=r0,
        d0=d0,
        reference=args.reference,
        asymmetry=False if args.no_asymmetry else "auto",
        per_chamber_law=args.per_chamber_law,
        fit_scale=args.fit_scale,
        fixed=_fixed(args.fix) or None,
        max_nfev=args.max_nfev,
    )
    print(res.report())
    if args.out:
        models = res.models
        flag = "" if res.success else " (NOT converged: the file records success=false)"
        if len(models) == 1:
            path = next(iter(models.values())).save(args.out)
            print(f"\nfitted model written to {path}{flag}")
        else:
            out = Path(args.out)
            for slot, m in models.items():
                path = m.save(out.with_name(f"{out.stem}_{slot}{out.suffix or '.json'}"))
                print(f"fitted model of {slot} written to {path}{flag}")
    return 0 if res.success else 1
