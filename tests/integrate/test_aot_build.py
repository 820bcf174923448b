"""A real ahead-of-time build (about 20 s): installed only after its own check, it gives a
new process numba's numbers bit for bit without importing numba, and calls it was not built
for, or a broken module, go to numba.

Everything runs in subprocesses with the cache in a temporary folder, so the test process
and the user's cache are untouched.
"""

import json
import os
import shutil
import subprocess
import sys

import pytest

from ogdenfit.integrate import aot

pytest.importorskip("numba")
if aot.compiler_problem() is not None:  # pragma: no cover - a machine without a C toolchain
    pytest.skip(f"cannot build here: {aot.compiler_problem()}", allow_module_level=True)

#: a simulation that is not the build's workload: N = 3, asymmetric chambers, another rate
PROBE = """
import hashlib, json, logging, sys, warnings
logging.disable(logging.WARNING)
warnings.simplefilter("ignore")
import numpy as np
import ogdenfit as of
from ogdenfit.integrate import aot, jit
law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
chambers = [of.Chamber(law, 0.01, 3e-4, c=c) for c in (0.02, 0.0, -0.02)]
chain = of.Chain(chambers, tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
tr = of.simulate(chain, of.Protocol.steps([(1.5e-8, 8e5), (-1.5e-8, 7.9e5)]))
grid = np.linspace(0.0, tr.t_end, 1001)
digest = hashlib.sha256(tr.volumes_at(grid).tobytes())
digest.update(repr([(e.t, e.chamber, e.kind) for e in tr.transition_events]).encode())
out = {"digest": digest.hexdigest(), "numba": "numba" in sys.modules, "loaded": aot.loaded(),
       "transitions": len(tr.transition_events)}
if "--odd-types" in sys.argv:  # a call the module was not built for: F-ordered arrays
    t = np.array([0.0, 1.0]); y = np.asfortranarray([[1.0, 5.0], [3.0, 7.0]])
    h = np.asfortranarray(np.zeros((1, 2)))
    from ogdenfit.integrate.dense_compiled import dense_at
    out["odd"] = dense_at(t, y, h, h, np.array([0.5])).tolist()
    out["numba_after_odd"] = "numba" in sys.modules
print(json.dumps(out))
"""


def _env(cache, **extra):
    env = {k: v for k, v in os.environ.items() if k != "OGDENFIT_AOT"}
    env.update(OGDENFIT_CACHE_DIR=str(cache), **extra)
    return env


def _run(args, env, timeout=900):
    out = subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, env=env, timeout=timeout
    )
    return out


def _probe(cache, *flags, **extra):
    out = _run(["-c", PROBE, *flags], _env(cache, **extra))
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cache = tmp_path_factory.mktemp("aot_cache")
    out = _run(["-m", "ogdenfit.integrate.aot_build"], _env(cache))
    assert out.returncode == 0, out.stdout + out.stderr
    return cache, out.stderr


def test_the_build_installs_a_checked_module_with_the_simulators_kernels(built):
    cache, log = built
    assert "checking the module against numba's kernels in a new process" in log
    manifests = list((cache / "aot").glob("ogdenfit_aot_*.json"))
    modules = [p for p in (cache / "aot").glob("ogdenfit_aot_*") if p.suffix != ".json"]
    assert len(manifests) == 1 and len(modules) == 1
    data = json.loads(manifests[0].read_text())
    for name in (
        "ogdenfit.simulation.chain_kernel.chain_piece_kernel.rodas4",
        "ogdenfit.simulation.chain_kernel.chain_piece_kernel.rodas5",
        "ogdenfit.integrate.dense_compiled.dense_at",
        "ogdenfit.simulation.event_kernels.threshold_crossings",
        "ogdenfit.simulation.stability_roots.screened_samples",
        "ogdenfit.simulation.stability_roots.stability_crossings",
    ):
        assert name in data["kernels"], name
    assert not list((cache / "aot").glob(".staging-*"))  # the staging folder is gone
    assert not list((cache / "aot").glob("*.lock"))  # and the lock released


def test_a_new_process_gets_numbas_numbers_without_importing_numba(built):
    cache, _ = built
    with_module, _ = _probe(cache)
    with_numba, _ = _probe(cache, OGDENFIT_AOT="0")
    assert with_module["loaded"] and not with_module["numba"]
    assert not with_numba["loaded"] and with_numba["numba"]
    assert with_module["transitions"] == with_numba["transitions"] > 0
    assert with_module["digest"] == with_numba["digest"]  # bit for bit


def test_a_call_with_other_argument_types_goes_to_numba(built):
    cache, _ = built
    res, _ = _probe(cache, "--odd-types")
    assert not res["numba"] and res["numba_after_odd"]  # the odd call, and only it, used numba
    assert res["odd"] == [[2.0, 6.0]]  # halfway between the two rows (h = 0)


def test_a_second_build_finds_it_built(built):
    cache, _ = built
    code = "from ogdenfit.cli import main; raise SystemExit(main(['compile']))"
    out = _run(["-c", code], _env(cache))
    assert out.returncode == 0, out.stderr
    assert "already built" in out.stdout


def test_a_broken_module_is_ignored_and_numba_runs(built, tmp_path):
    cache, _ = built
    broken = tmp_path / "broken"
    shutil.copytree(cache, broken)
    for p in (broken / "aot").glob("ogdenfit_aot_*"):
        if p.suffix != ".json":
            p.write_bytes(p.read_bytes()[:4096])  # a truncated shared object
    res, _ = _probe(broken)
    good, _ = _probe(cache)
    assert not res["loaded"] and res["numba"] and res["digest"] == good["digest"]


def test_the_loader_names_a_damaged_module(built, tmp_path, monkeypatch, caplog):
    cache, _ = built
    broken = tmp_path / "damaged"
    shutil.copytree(cache, broken)
    module = next(p for p in (broken / "aot").glob("ogdenfit_aot_*") if p.suffix != ".json")
    data = bytearray(module.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte: the length is right, the content is not
    module.write_bytes(bytes(data))
    monkeypatch.setenv("OGDENFIT_CACHE_DIR", str(broken))
    monkeypatch.delenv("OGDENFIT_AOT", raising=False)
    monkeypatch.setattr(aot, "_LOADED", None)
    monkeypatch.setattr(aot, "_MODULE", None)
    with caplog.at_level("WARNING", logger="ogdenfit.integrate.aot"):
        assert aot.entries("ogdenfit.integrate.dense_compiled.dense_at") == ()
    assert "does not match its manifest" in caplog.text and module.name in caplog.text
