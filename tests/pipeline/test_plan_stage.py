"""The ``[plan]`` stage: a planned pump protocol in a report section, verified by simulation;
an unreachable target is reported as such; bad keys and values name the table and key.

Every verified plan is simulated again here with the public ``of.simulate`` from the plan's
initial stretches, and the state at the end of every hold is read, independently of the
planner's own verification. Chains: the paper's chambers (as in the bundled scene
``recording3``), tubes 0.4 m x 1.5 mm, glycerol 1.2 Pa s, 1260 kg/m^3.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

import ogdenfit as of
from ogdenfit.pipeline.runner import run_scene
from ogdenfit.pipeline.scene_loader import bundled_scene_path, load_scene
from ogdenfit.pipeline.scene_reader import SceneError
from ogdenfit.pipeline.stage import StageError

CHAMBER = """
[chamber]
law = "ogden3"
params = { mu = ["0.63 MPa", "0.0012 MPa", "-0.01 MPa"], alpha = [1.3, 5.0, -2.0] }
r0 = "10 mm"
d0 = "0.3 mm"
"""

SIMULATE = """
[simulate]
chambers = {n}
asymmetry = {asymmetry}
tube = {{ length = "0.4 m", radius = "1.5 mm" }}
fluid = {{ viscosity = "1.2 Pa*s", density = "1260 kg/m^3" }}
protocol = [{{ inflow = "0.06 mL/min", duration = "10 min" }}]
"""


def scene_path(tmp_path: Path, plan: str, n: int = 3, asymmetry: str = "", extra: str = ""):
    asym = asymmetry or "[" + ", ".join(["0.0"] * n) + "]"
    text = CHAMBER + SIMULATE.format(n=n, asymmetry=asym) + extra + "[plan]\n" + plan + "\n"
    path = tmp_path / "p.toml"
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def rest_states(chain, p) -> list[str]:
    """The state at the end of every hold of the plan's protocol, simulated afresh."""
    tr = of.simulate(chain, p.protocol, initial_stretch=p.initial_stretch)
    assert tr.stopped is None
    ends = np.cumsum([d for _, d in p.pump_steps])[1::2]
    return ["".join(str(int(b)) for b in row[::-1]) for row in tr.labels_at(ends)]


def test_a_target_of_three_chambers_is_planned_and_verified(tmp_path):
    res = run_scene(load_scene(scene_path(tmp_path, 'target = "010"\nrate = "3.6 mL/h"')))
    sec = res.section("plan")
    p = sec.value
    assert res.stage_names == ("chamber", "simulate", "plan", "provenance")
    assert p.reachable and p.verified
    chain = res.section("simulate").value.chain
    assert [p.start, *rest_states(chain, p)] == list(p.simulated_path)
    assert p.simulated_path[-1] == "010"
    assert sec.extra["verdict"] == "verified"
    assert ("graph", "built here") in sec.facts
    proto = next(t for t in sec.tables if t.key == "protocol")
    assert len(proto.rows) == 2 * len(p.steps)  # a pump row and a hold row per edge
    assert [r[7] for r in proto.rows[1::2]] == list(p.simulated_path[1:])
    assert [f.key for f in sec.figures] == ["run"]


def test_a_list_of_targets_reuses_the_graph_stage(tmp_path):
    path = scene_path(tmp_path, 'target = ["011", "100"]', extra="[graph]\nscan = 4\n")
    res = run_scene(load_scene(path))
    sec = res.section("plan")
    p = sec.value
    assert ("graph", "the [graph] stage's") in sec.facts
    assert p.verified and p.simulated_path[-1] == "100" and "011" in p.simulated_path
    chain = res.section("simulate").value.chain
    assert [p.start, *rest_states(chain, p)] == list(p.simulated_path)


def test_an_unreachable_target_is_reported_and_strict_fails(tmp_path):
    # c = (0, 0.3): at 1e-9 m^3/s no edge leads into 10 (docs/guide/equilibria.md)
    path = scene_path(tmp_path, 'target = "10"', n=2, asymmetry="[0.0, 0.3]")
    sec = run_scene(load_scene(path)).section("plan")
    assert not sec.value.reachable
    assert sec.extra["verdict"] == "UNREACHABLE"
    assert "not reachable" in sec.summary and "00, 01, 11" in sec.summary
    assert not sec.tables and not sec.figures
    strict = scene_path(tmp_path, 'target = "10"\nstrict = true', n=2, asymmetry="[0.0, 0.3]")
    with pytest.raises(StageError, match="strict: the plan is unreachable"):
        run_scene(load_scene(strict))


@pytest.mark.parametrize(
    ("plan", "needle"),
    [
        ('target = "010"\nrate = "1e-9"', "[plan] rate = '1e-9': is a plain number"),
        ('target = "010"\nrate = "-0.06 mL/min"', "[plan] rate = '-0.06 mL/min': must be > 0"),
        ('target = "012"', "[plan] target = '012': expected a binary state"),
        ('target = ["010", "1a1"]', "[plan] target[1] = '1a1': expected a binary state"),
        ("target = 10", "[plan] target = 10: expected a binary state"),
        ('target = "010"\ntour = 4', "give 'target' (states to visit) or 'tour', not both"),
        ("tour = 0", "[plan] tour = 0: must be >= 1"),
        ('tour = 4\nstart = "2"', "[plan] start = '2': expected a binary state"),
        ("strict = true", "[plan]"),  # neither target nor tour
        ('tour = 4\ntargets = "01"', "[plan]"),  # an unknown key
    ],
)
def test_bad_keys_name_the_table_and_key(tmp_path, plan, needle):
    with pytest.raises(SceneError) as err:
        load_scene(scene_path(tmp_path, plan))
    assert needle in str(err.value)


@pytest.mark.parametrize(
    ("plan", "key"), [('target = "01"', "target"), ('tour = 3\nstart = "0000"', "start")]
)
def test_a_state_of_the_wrong_length_names_the_key(tmp_path, plan, key):
    with pytest.raises(SceneError, match=rf"\[plan\] {key} = '0+1?': expected 3 characters"):
        run_scene(load_scene(scene_path(tmp_path, plan)))


def test_the_bundled_tour_visits_16_states_verified_by_simulation():
    res = run_scene(load_scene(bundled_scene_path("tour5"), quick=True))
    p = res.section("plan").value
    chain = res.section("simulate").value.chain
    assert chain.n == 5
    assert p.verified
    assert len(set(p.simulated_path)) >= 16
    rest = rest_states(chain, p)  # independently of the planner's verification
    assert [p.start, *rest] == list(p.simulated_path)
    assert len(set(rest) | {"00000"}) >= 16


def test_a_failed_verification_is_reported_and_strict_fails(tmp_path, monkeypatch):
    import dataclasses

    from ogdenfit.analysis import input_planner

    real = input_planner.plan

    def unverified(*args, **kwargs):  # the planner's answer when the simulation disagrees
        p = real(*args, **kwargs)
        return dataclasses.replace(p, verified=False, reason="the simulated run ended in 011")

    monkeypatch.setattr(input_planner, "plan", unverified)
    sec = run_scene(load_scene(scene_path(tmp_path, 'target = "010"'))).section("plan")
    assert sec.extra["verdict"] == "NOT VERIFIED"
    assert "NOT verified: the simulated run ended in 011" in sec.summary
    assert ("verdict", "NOT VERIFIED: the simulated run ended in 011") in sec.facts
    strict = scene_path(tmp_path, 'target = "010"\nstrict = true')
    with pytest.raises(StageError, match="not verified by simulation: the simulated run ended"):
        run_scene(load_scene(strict))
