"""``ogdenfit fit DATA --law ... [--out model.json]``."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import ogdenfit as of
from ogdenfit.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "treloar1944.csv"


def test_fit_prints_the_report_and_saves_the_model(tmp_path, capsys):
    out = tmp_path / "gent.json"
    code = main(["fit", str(DATA), "--law", "gent", "--starts", "3", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    assert text.startswith("ogdenfit fit: gent") and "covariance" in text
    assert f"fitted model written to {out}" in text
    model = of.load_model(out)
    direct = of.fit("gent", of.load_calibration(DATA), starts=3)
    assert model.law.params == pytest.approx(direct.law.params, rel=1e-9)


def test_bundled_dataset_by_name_with_fixed_exponents(capsys):
    code = main(
        [
            "fit",
            "synthetic_balloons",
            "--law",
            "ogden2",
            "--starts",
            "1",
            "--fix",
            "alpha_1=1.3",
            "--fix",
            "alpha_2=5",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert "alpha_1" in text and "fixed" in text and "c[C]" in text


def test_bad_input_exit_code_and_messages(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "nope.csv")]) == 2
    assert "no bundled dataset of that name" in capsys.readouterr().err
    assert main(["fit", str(DATA), "--fix", "alpha_1"]) == 2
    assert "--fix needs NAME=VALUE" in capsys.readouterr().err
    copy = tmp_path / "t.csv"
    shutil.copy(DATA, copy)
    assert main(["fit", str(copy), "--law", "gent", "--out", str(copy)]) == 2
    assert "refusing to overwrite the input" in capsys.readouterr().err
    assert copy.read_bytes() == DATA.read_bytes()


def test_a_fit_that_did_not_converge_exits_1(capsys):
    code = main(["fit", str(DATA), "--law", "ogden3", "--starts", "1", "--max-nfev", "2"])
    assert code == 1
    assert "NOT CONVERGED" in capsys.readouterr().out


def test_a_fit_does_not_import_emcee():
    """Heavy optional machinery stays out: a fit (lmfit) in a fresh interpreter loads no emcee."""
    import subprocess
    import sys

    code = (
        "import sys, ogdenfit as of\n"
        f"r = of.fit('gent', of.load_calibration({str(DATA)!r}), starts=1)\n"
        "assert r.success\n"
        "print('emcee' in sys.modules, 'lmfit' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]
