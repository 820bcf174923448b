"""Options the commands share: NAME=VALUE lists, quantities, outputs that would be inputs."""

from __future__ import annotations

import os

import pytest

from ogdenfit.cli.options import name_values, positive_quantity, refuse_input


def test_name_values():
    assert name_values([" a = 1 ", "b=x=y"], "--fix", "a=1") == {"a": "1", "b": "x=y"}
    assert name_values([], "--fix", "a=1") == {}
    for bad in ("a", "=1", "a= "):
        with pytest.raises(ValueError, match=r"--prior needs NAME=PRIOR, e\.g\. 'mu=normal"):
            name_values([bad], "--prior", "mu=normal(1, 2)", "NAME=PRIOR")


def test_positive_quantity():
    assert positive_quantity("1.5 mm", "length", "--r0") == pytest.approx(1.5e-3)
    assert positive_quantity("0.4", "length", "--tube-length") == 0.4
    assert positive_quantity("6 mL/min", "volume_rate", "--rate") == pytest.approx(1e-7)
    with pytest.raises(ValueError, match="--tube-radius must be a length > 0; got '-1'"):
        positive_quantity("-1", "length", "--tube-radius")
    with pytest.raises(ValueError, match="--r0"):
        positive_quantity("12 kPa", "length", "--r0")


def test_refuse_input(tmp_path, monkeypatch):
    data = tmp_path / "data.csv"
    data.write_text("x\n")
    monkeypatch.chdir(tmp_path)
    refuse_input(None, [data])  # no output: nothing to check
    refuse_input(tmp_path / "out.json", [data, None, "missing.csv"])
    for same in (data, "data.csv", f".{os.sep}data.csv"):
        with pytest.raises(ValueError, match="is an input file; refusing to overwrite the input"):
            refuse_input(same, [None, "data.csv"])
    with pytest.raises(ValueError, match="^--corner 'data.csv'"):
        refuse_input("data.csv", [data], "--corner")
