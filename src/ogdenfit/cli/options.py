"""Options and checks that several commands share.

* :func:`add_data_options`, :func:`load_data` -- how ``DATA`` is read (``fit``, ``sample``);
* :func:`add_logging_flags`, :func:`configure_logging` -- ``-v``/``-q`` after the command name
  (``run``, ``report``);
* :func:`positive_quantity` -- a number in SI or a quantity string such as ``"12 mm"``;
* :func:`name_values` -- repeated ``NAME=VALUE`` options (``--fix``, ``--prior``);
* :func:`refuse_input` -- an output path that would overwrite an input is refused.

Light: the science is imported inside the functions that need it.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Iterable
from typing import Any

from ogdenfit.core.atomic import overwritten_input

__all__ = [
    "add_data_options",
    "add_logging_flags",
    "configure_logging",
    "load_data",
    "name_values",
    "positive_quantity",
    "refuse_input",
]


# ---------------------------------------------------------------------------- data
def add_data_options(p: argparse.ArgumentParser) -> None:
    """The options that say how ``DATA`` is read (``ogdenfit fit`` and ``ogdenfit sample``)."""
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


def load_data(args: argparse.Namespace, command: str) -> tuple[Any, float | None, float | None]:
    """``DATA`` of a command (a file or a bundled dataset name), with ``--r0``/``--d0`` (m).

    Uses ``args.data``, ``args.kind``, ``args.r0``, ``args.d0``, ``args.drop_invalid`` and
    ``args.duplicates``. The loader's advice is given in the command's own options
    (``--drop-invalid``, ``--duplicates keep``) and its warnings are printed as
    ``ogdenfit COMMAND: warning: ...`` on stderr.
    """
    from ogdenfit.core.warn import recorded_warnings
    from ogdenfit.data import DataError, DataWarning
    from ogdenfit.data.datasets import load_calibration_or_dataset
    from ogdenfit.data.units import as_length

    r0 = as_length(args.r0, "--r0")
    d0 = as_length(args.d0, "--d0")
    with recorded_warnings(DataWarning) as caught:
        try:
            data = load_calibration_or_dataset(
                args.data,
                kind=args.kind,
                r0=r0,
                d0=d0,
                drop_invalid=args.drop_invalid,
                duplicates=args.duplicates,
            )
        except DataError as exc:  # the loader's advice, in the command's options
            raise DataError(str(exc).replace("drop_invalid=True", "--drop-invalid")) from None
    for text in caught:
        text = text.replace("pass duplicates='keep'", "pass --duplicates keep")
        print(f"ogdenfit {command}: warning: {text}", file=sys.stderr)
    return data, r0, d0


# ---------------------------------------------------------------------------- logging
def add_logging_flags(p: argparse.ArgumentParser) -> None:
    """``-v``/``-q`` on a subcommand too (``ogdenfit run -q``), without clobbering the
    top-level flags (``ogdenfit -q run``)."""
    p.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=argparse.SUPPRESS,
        help="more logging (-vv for debug)",
    )
    p.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=argparse.SUPPRESS,
        help="only errors; no progress bars",
    )


def configure_logging(args: argparse.Namespace) -> None:
    """Set the log level from ``-v``/``-q`` wherever they were given."""
    quiet = getattr(args, "quiet", False)
    verbose = getattr(args, "verbose", 0) or 0
    level = logging.ERROR if quiet else logging.WARNING - 10 * min(verbose, 2)
    logging.getLogger().setLevel(level)
    logging.getLogger("ogdenfit").setLevel(level)


# ---------------------------------------------------------------------------- values
def positive_quantity(text: str, family: str, option: str) -> float:
    """A value > 0 in SI units: a number (already SI) or a quantity such as ``"12 mm"``
    (:func:`ogdenfit.data.units.positive_si`; ``family`` one of
    :data:`ogdenfit.data.units.FAMILIES`, ``option`` named in messages).
    """
    from ogdenfit.data.units import positive_si

    value = positive_si(text, family, option)
    if value is None:
        raise ValueError(f"{option} needs a value")
    return value


def name_values(
    items: Iterable[str], option: str, example: str, form: str = "NAME=VALUE"
) -> dict[str, str]:
    """Repeated ``NAME=VALUE`` options as a dict (names and values stripped).

    Parameters
    ----------
    items : iterable of str
        The option's values, e.g. ``["alpha_1=1.3"]``.
    option : str
        The option (``"--fix"``), for messages.
    example : str
        One well-formed item, shown when an item is not ``NAME=VALUE``.
    form : str
        How the message writes an item (the option's metavar, ``"NAME=PRIOR"``).

    Raises
    ------
    ValueError
        For an item without ``=``, an empty name or an empty value.
    """
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise ValueError(f"{option} needs {form}, e.g. {example!r}; got {item!r}")
        out[name.strip()] = value.strip()
    return out


# ---------------------------------------------------------------------------- output
def refuse_input(
    path: str | os.PathLike[str] | None,
    inputs: Iterable[str | os.PathLike[str] | None],
    option: str = "--out",
) -> None:
    """Raise ``ValueError`` when the output ``path`` is one of the existing ``inputs``.

    ``None`` (no output, or an input not given) is skipped; paths are compared resolved, so
    ``./m.json`` and ``m.json`` are one file.
    """
    if path and overwritten_input(path, [p for p in inputs if p and os.path.exists(p)]):
        raise ValueError(
            f"{option} {str(path)!r} is an input file; refusing to overwrite the input"
        )
