"""Bundled datasets: registry, provenance, and the synthetic set against its stored truth."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.data import CalibrationData, Recording, datasets

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "scripts" / "make_synthetic_balloons.py"


def test_names_and_every_dataset_loads_cleanly() -> None:
    assert {"treloar1944", "synthetic_balloons"} <= set(datasets.names())
    for name in datasets.names():
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            obj = datasets.load(name)
        entry = datasets.info(name)
        expected = CalibrationData if entry.kind == "calibration" else Recording
        assert isinstance(obj, expected) and len(obj) > 0
        assert obj.name == name
        assert obj.sources[-1].name == f"ogdenfit:{entry.file}"
        assert len(obj.sources[-1].sha256) == 64


def test_provenance_says_real_or_synthetic_and_where_from() -> None:
    treloar = datasets.provenance("treloar1944")
    assert "REAL" in treloar and "Treloar" in treloar and "Chongran-Zhao" in treloar
    balloons = datasets.provenance("synthetic_balloons")
    assert "SYNTHETIC" in balloons and "make_synthetic_balloons.py" in balloons


def test_every_bundled_file_is_registered_and_described() -> None:
    root = Path(str(datasets.data_root()))
    readme = (root / "README.md").read_text(encoding="utf-8")
    registered = {datasets.info(n).file for n in datasets.names()}
    truths = {datasets.info(n).truth for n in datasets.names()} - {None}
    for f in root.rglob("*"):
        if f.is_file() and f.suffix in {".csv", ".tsv", ".xlsx", ".json"}:
            rel = f.relative_to(root).as_posix()
            assert rel in registered | truths, f"{rel} has no registry entry in datasets.py"
    for name in datasets.names():
        assert f"## {name}" in readme, f"data/README.md has no section for {name}"


def test_unknown_name_suggests_close_ones() -> None:
    with pytest.raises(ValueError, match="did you mean 'treloar1944'"):
        datasets.load("treloar")
    with pytest.raises(ValueError, match="no stored truth"):
        datasets.truth("treloar1944")


def test_loader_options_pass_through() -> None:
    data = datasets.load("synthetic_balloons", branch="loading", name="all-loading")
    assert set(data.frame["branch"]) == {"loading"} and data.name == "all-loading"


def _truth_chambers():
    truth = datasets.truth("synthetic_balloons")
    law = of.laws.from_dict(truth["law"])
    chambers = {
        cid: of.Chamber(law, r0=c["r0_m"], d0=c["d0_m"], c=c["c"])
        for cid, c in truth["chambers"].items()
    }
    return truth, law, chambers


def test_truth_is_a_modest_latex_like_ogden_law_with_its_window_inside_1_to_4() -> None:
    truth, law, chambers = _truth_chambers()
    assert law.name in {"ogden2", "ogden3"} and law.stability_violations() == []
    assert truth["chambers"][truth["reference_chamber"]]["c"] == 0.0
    assert len({c["c"] for c in truth["chambers"].values()}) == 4
    for cid, ch in chambers.items():
        lp = ch.limit_points()
        stored = truth["chambers"][cid]
        assert lp is not None and lp.is_bistable
        assert 1.0 < lp.lam_a < lp.lam_b < 4.0
        # the script's own root finding (numpy/scipy only) agrees with the foundation
        assert lp.lam_a == pytest.approx(stored["lam_a"], rel=1e-8)
        assert lp.lam_b == pytest.approx(stored["lam_b"], rel=1e-8)
        assert lp.p_a == pytest.approx(stored["p_a_Pa"], rel=1e-8)
        assert lp.p_b == pytest.approx(stored["p_b_Pa"], rel=1e-8)


def test_synthetic_points_follow_the_truth_within_the_stated_noise() -> None:
    truth, _, chambers = _truth_chambers()
    data = datasets.load("synthetic_balloons")
    assert data.chamber_ids == tuple(truth["chambers"])
    z = []
    for cid, ch in chambers.items():
        sel = data.select(chamber=cid)
        assert sel.chambers[cid].r0 == pytest.approx(truth["chambers"][cid]["r0_m"], rel=1e-12)
        assert sel.chambers[cid].d0 == pytest.approx(truth["chambers"][cid]["d0_m"], rel=1e-12)
        assert sel.stretch.min() == 1.0 and 3.99 <= sel.stretch.max() <= 4.01
        p_true = ch.pressure(sel.stretch)
        noise = truth["noise"]
        sigma_model = np.sqrt(noise["sigma0_Pa"] ** 2 + (noise["rel"] * p_true) ** 2)
        # written in kPa to 4 decimals: rounding error <= 0.05 Pa
        np.testing.assert_allclose(sel.sigma, sigma_model, rtol=0, atol=0.05 + 1e-9)
        z.append((sel.value - p_true) / sel.sigma)
    z = np.concatenate(z)
    n = len(z)
    # standardised residuals of independent N(0, 1) noise: mean ~ N(0, 1/n), var ~ 1 +- sqrt(2/n)
    assert abs(z.mean()) < 4 / np.sqrt(n)
    assert abs(z.var() - 1) < 4 * np.sqrt(2 / n)
    assert np.abs(z).max() < 5


def test_unloading_points_sample_the_same_curve_between_the_loading_points() -> None:
    data = datasets.load("synthetic_balloons").select(chamber="A")
    load, unload = data.select(branch="loading"), data.select(branch="unloading")
    assert len(load) == 41 and len(unload) == 40
    assert np.all(np.diff(load.stretch) > 0) and np.all(np.diff(unload.stretch) < 0)


@pytest.mark.skipif(not SCRIPT.exists(), reason="scripts/ is not part of this source tree")
def test_committed_files_are_what_the_seeded_script_makes() -> None:
    spec = importlib.util.spec_from_file_location("make_synthetic_balloons", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    csv_text, truth_text = module.generate()
    root = Path(str(datasets.data_root()))
    assert (root / "synthetic_balloons.csv").read_text(encoding="utf-8") == csv_text
    assert (root / "synthetic_balloons_truth.json").read_text(encoding="utf-8") == truth_text


def test_repository_fallback_points_at_data_folder() -> None:
    root = Path(str(datasets.data_root()))
    assert (root / "treloar1944.csv").is_file()
    assert (
        Path(str(datasets.path("treloar1944"))).read_bytes()
        == (root / "treloar1944.csv").read_bytes()
    )


def test_bundled_data_are_reachable_from_a_normal_install(tmp_path):
    """After a normal (non-editable) install, as CI's ``pip install .`` makes it, every dataset
    loads from the package's own copy (``ogdenfit/_bundled_data``) in any working directory,
    with no source tree on the path (``python -I``)."""
    code = (
        "import json, ogdenfit, ogdenfit.data.datasets as d\n"
        "print(json.dumps({'file': ogdenfit.__file__, 'root': str(d.data_root()),\n"
        "                  'n': {n: len(d.load(n)) for n in d.names()}}))\n"
    )
    out = subprocess.run(
        [sys.executable, "-I", "-c", code], cwd=tmp_path, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    if Path(info["file"]).resolve().is_relative_to(REPO / "src"):
        pytest.skip("ogdenfit is installed in editable mode here (CI installs it normally)")
    assert Path(info["root"]).name == "_bundled_data"
    assert info["n"] == {n: len(datasets.load(n)) for n in datasets.names()}
