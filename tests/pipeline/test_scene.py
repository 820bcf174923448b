"""Scene files: parsing, units, validation errors (file, key, value named), stage selection."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ogdenfit.pipeline.scene_loader import (
    bundled_scene_path,
    bundled_scenes,
    load_scene,
    parse_overrides,
    resolve_scene_argument,
    scene_from_dict,
)
from ogdenfit.pipeline.scene_reader import SceneError, Where, to_si
from ogdenfit.pipeline.stages import STAGE_NAMES, get_stage, stages_of

CHAMBER = """
[chamber]
law = "ogden3"
r0 = "10 mm"
d0 = "0.3 mm"
"""


def write(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def error_of(tmp_path: Path, text: str, name: str = "scene.toml") -> str:
    with pytest.raises(SceneError) as info:
        load_scene(write(tmp_path, text, name))
    return str(info.value)


# ---------------------------------------------------------------------------- units
@pytest.mark.parametrize(
    ("value", "family", "expected"),
    [
        ("10 mm", "length", 0.01),
        ("1.5 cm", "length", 0.015),
        (0.01, "length", 0.01),
        ("0.63 MPa", "pressure", 0.63e6),
        ("1 bar", "pressure", 1e5),
        ("1.2 Pa*s", "viscosity", 1.2),
        ("10 cP", "viscosity", 0.01),  # 1 cP = 1 mPa s
        ("1.26 g/cm^3", "density", 1260.0),
        ("6 mL/min", "volume_rate", 6e-6 / 60.0),
        ("-6 mL/min", "volume_rate", -6e-6 / 60.0),
        ("2 h", "time", 7200.0),
        ("1 L", "volume", 1e-3),
    ],
)
def test_quantities_are_converted_to_si(value, family, expected):
    assert math.isclose(to_si(value, family, Where("s.toml", "t", "k")), expected, rel_tol=1e-12)


def test_every_family_of_the_unit_table_reads_in_scenes():
    from ogdenfit.data.units import FAMILIES

    where = Where("s.toml", "t", "k")
    for family, fam in FAMILIES.items():
        if family != "dimensionless":
            assert math.isclose(to_si(f"2 {fam.si}", family, where), 2.0, rel_tol=1e-12)
        assert to_si(2, family, where) == 2.0


def test_bad_units_name_file_table_key_and_value(tmp_path):
    msg = error_of(tmp_path, CHAMBER.replace('"10 mm"', '"10 s"'))
    assert msg.startswith("scene.toml: [chamber] r0 = '10 s':")
    assert "is a time, but a length is expected" in msg
    msg = error_of(tmp_path, CHAMBER.replace('"10 mm"', '"10 furlongz"'))
    assert "r0 = '10 furlongz'" in msg and "pint" in msg
    msg = error_of(tmp_path, CHAMBER.replace('"10 mm"', "true"))
    assert "r0 = true" in msg and "number" in msg


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        (('"10 mm"', '"-10 mm"'), "r0 = '-10 mm': must be > 0"),
        (('"0.3 mm"', '"12 mm"'), "d0 = '12 mm': must be smaller than r0"),
        (('d0 = "0.3 mm"', 'd0 = "0.3 mm"\nc = -1.5'), "c = -1.5: must be > -1"),
        (('d0 = "0.3 mm"', 'd0 = "0.3 mm"\nlam_max = 0.5'), "lam_max = 0.5: must be >= 1"),
        (('d0 = "0.3 mm"', 'd0 = "0.3 mm"\nparams = {mu = 1}'), "mu = 1: expected a list"),
        (
            ('d0 = "0.3 mm"', 'd0 = "0.3 mm"\nparams = {mu = [1e5, 2e3], alpha = [2.0]}'),
            "expected 2 values",
        ),
        (('d0 = "0.3 mm"', 'd0 = "0.3 mm"\nparams = {mu_1 = 1e5}'), "missing mu_2"),
    ],
)
def test_impossible_values_are_rejected(tmp_path, change, fragment):
    msg = error_of(tmp_path, CHAMBER.replace(*change))
    assert msg.startswith("scene.toml: [chamber")
    assert fragment in msg


def test_gent_parameter_outside_its_range(tmp_path):
    text = CHAMBER.replace('"ogden3"', '"gent"') + "params = { mu = 4e5, jm = -3 }\n"
    msg = error_of(tmp_path, text)
    assert "[chamber.params] jm = -3.0" in msg and "outside" in msg


# ---------------------------------------------------------------------------- keys and tables
def test_unknown_key_lists_close_matches_and_known_keys(tmp_path):
    msg = error_of(tmp_path, CHAMBER + "lam_maks = 5\n")
    assert "[chamber]: unknown key 'lam_maks'; did you mean 'lam_max'?" in msg
    assert "known keys: law" in msg


def test_misspelt_required_key_points_at_the_misspelling(tmp_path):
    msg = error_of(tmp_path, CHAMBER.replace("r0 =", "rr0 ="))
    assert "missing required key 'r0' (is 'rr0' a misspelling of it?)" in msg


def test_unknown_table_has_close_matches(tmp_path):
    msg = error_of(tmp_path, CHAMBER.replace("[chamber]", "[chamer]"))
    assert "unknown table [chamer]; did you mean 'chamber'?" in msg


def test_unknown_law_has_close_matches(tmp_path):
    msg = error_of(tmp_path, CHAMBER.replace('"ogden3"', '"mooney-rivlyn"'))
    assert "law = 'mooney-rivlyn': unknown law; did you mean 'mooney-rivlin'" in msg


def test_invalid_toml_gives_line_and_column(tmp_path):
    msg = error_of(tmp_path, "[chamber\nlaw = 1\n")
    assert msg.startswith("scene.toml: invalid TOML") and "line 1" in msg


def test_scene_header_and_report_options(tmp_path):
    scene = load_scene(
        write(
            tmp_path,
            '[scene]\ntitle = "T"\nseed = 7\n[report]\nfigures = "svg"\ndpi = 80\n' + CHAMBER,
        )
    )
    assert (scene.title, scene.seed, scene.figure_format, scene.dpi) == ("T", 7, "svg", 80)
    msg = error_of(tmp_path, '[report]\nfigures = "jpeg"\n' + CHAMBER)
    assert "[report] figures = 'jpeg': must be one of 'png', 'svg'" in msg
    msg = error_of(tmp_path, "[scene]\nseed = -1\n" + CHAMBER)
    assert "[scene] seed = -1: must be >= 0" in msg


# ---------------------------------------------------------------------------- files
def test_files_resolve_relative_to_the_scene_file(tmp_path, monkeypatch):
    sub = tmp_path / "study"
    sub.mkdir()
    (sub / "inflation.csv").write_text(
        "stretch,pressure [kPa]\n1.0,0\n1.2,5\n1.5,8\n", encoding="utf-8"
    )
    scene_path = write(sub, '[data]\nfile = "inflation.csv"\n')
    monkeypatch.chdir(tmp_path)  # elsewhere: the path must not depend on the cwd
    scene = load_scene(scene_path)
    assert scene.configs["data"].files == ((sub / "inflation.csv").resolve(),)
    assert (sub / "inflation.csv").resolve() in scene.inputs()
    assert scene_path.resolve() in scene.inputs()


def test_missing_data_file_is_named_with_where_it_was_looked_for(tmp_path):
    msg = error_of(tmp_path, '[data]\nfile = "nope.csv"\n')
    assert "scene.toml: [data] file = 'nope.csv': file not found" in msg
    assert str(tmp_path.resolve() / "nope.csv") in msg
    msg = error_of(tmp_path, '[data]\nfiles = ["nope.csv"]\n')
    assert "files[0] = 'nope.csv': file not found" in msg


def test_bundled_dataset_by_name(tmp_path):
    scene = load_scene(write(tmp_path, '[data]\ndataset = "treloar1944"\n'))
    assert scene.configs["data"].dataset == "treloar1944"
    msg = error_of(tmp_path, '[data]\ndataset = "treloar"\n')
    assert "dataset = 'treloar': no bundled dataset of that name; did you mean 'treloar1944'" in msg
    msg = error_of(tmp_path, '[data]\ndataset = "treloar1944"\nfile = "x.csv"\n')
    assert "file = 'x.csv': file not found" in msg or "exactly one of" in msg


def test_data_needs_one_source(tmp_path):
    msg = error_of(tmp_path, "[data]\n")
    assert "[data]: give exactly one of 'dataset'" in msg


def test_loader_options_are_validated_before_running(tmp_path):
    msg = error_of(tmp_path, '[data]\ndataset = "synthetic_balloons"\nr0 = "3 kPa"\n')
    assert "[data] r0 = '3 kPa'" in msg
    msg = error_of(tmp_path, '[data]\ndataset = "synthetic_balloons"\nkinds = ["uniaxal"]\n')
    assert "'uniaxal' is not one of" in msg and "did you mean 'uniaxial'" in msg


def test_scene_file_not_found_and_bundled_names():
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene("no/such/scene.toml")
    with pytest.raises(SceneError, match="bundled"):
        resolve_scene_argument("no-such-bundled-scene")


# ---------------------------------------------------------------------------- overrides
def test_overrides_are_toml_values_applied_before_validation(tmp_path):
    assert parse_overrides(["a.b=3", "a.c=true", 'a.d="x"', "a.e=[1, 2]", "a.f=plain"]) == {
        "a.b": 3,
        "a.c": True,
        "a.d": "x",
        "a.e": [1, 2],
        "a.f": "plain",
    }
    with pytest.raises(SceneError, match="TABLE.KEY=VALUE"):
        parse_overrides(["nokey"])
    path = write(tmp_path, CHAMBER)
    scene = load_scene(path, overrides={"chamber.c": 0.25, "scene.seed": 5})
    assert scene.configs["chamber"].c == 0.25 and scene.seed == 5
    assert dict(scene.overrides) == {"chamber.c": 0.25, "scene.seed": 5}
    with pytest.raises(SceneError, match="c = -3"):
        load_scene(path, overrides={"chamber.c": -3})


def test_an_override_never_adds_a_stage(tmp_path):
    path = write(tmp_path, CHAMBER)
    with pytest.raises(SceneError, match=r"--set data.dataset: the scene has no \[data\] table"):
        load_scene(path, overrides={"data.dataset": "treloar1944"})


def test_quick_budgets_come_from_the_scene_itself(tmp_path):
    text = "[scene]\nquick = { chamber = { lam_max = 3.0 } }\n" + CHAMBER + "lam_max = 8.0\n"
    path = write(tmp_path, text)
    assert load_scene(path).configs["chamber"].lam_max == 8.0
    scene = load_scene(path, quick=True, overrides={"chamber.c": 0.1})
    assert scene.configs["chamber"].lam_max == 3.0 and scene.quick
    assert dict(scene.overrides) == {"chamber.lam_max": 3.0, "chamber.c": 0.1}
    bad = write(tmp_path, "[scene]\nquick = { sample = { steps = 10 } }\n" + CHAMBER, "b.toml")
    with pytest.raises(
        SceneError,
        match=r"b.toml: \[scene\] quick: sample.steps: the scene "
        r"has no \[sample\] table",
    ):
        load_scene(bad, quick=True)


# ---------------------------------------------------------------------------- stages
def test_a_stage_runs_exactly_when_its_table_is_present(tmp_path):
    scene = load_scene(write(tmp_path, CHAMBER))
    assert scene.stage_names == ("chamber", "provenance")
    scene = load_scene(write(tmp_path, '[data]\ndataset = "treloar1944"\n' + CHAMBER))
    assert scene.stage_names == ("data", "chamber", "provenance")
    assert [s.name for s in stages_of(scene)] == list(scene.stage_names)


def test_scene_from_dict_matches_the_file_form(tmp_path):
    d = {"chamber": {"law": "ogden3", "r0": "10 mm", "d0": "0.3 mm"}}
    a = scene_from_dict(d, name="x")
    b = load_scene(write(tmp_path, CHAMBER))
    assert a.configs["chamber"] == b.configs["chamber"]
    assert d == {"chamber": {"law": "ogden3", "r0": "10 mm", "d0": "0.3 mm"}}  # not mutated


def test_registry_is_consistent():
    names = [get_stage(n).name for n in STAGE_NAMES]
    assert names == list(STAGE_NAMES)
    tables = [get_stage(n).table for n in STAGE_NAMES if get_stage(n).table]
    assert len(tables) == len(set(tables))
    templates = Path(__file__).resolve().parents[2] / "src/ogdenfit/report/templates/sections"
    for n in STAGE_NAMES:
        assert (templates / f"{n}.html.j2").is_file(), f"stage {n} has no template partial"
        assert get_stage(n).title and get_stage(n).description
    for i, n in enumerate(STAGE_NAMES):  # run order: what a stage may need comes earlier
        stage = get_stage(n)
        doc = (stage.__class__.__module__, stage.run.__doc__)
        assert doc[0] == f"ogdenfit.pipeline.stages.{n}_stage"
        assert STAGE_NAMES.index(n) == i


def test_validating_every_stage_imports_no_heavy_module():
    code = (
        "import json, sys; import ogdenfit.pipeline.stages as s\n"
        "from ogdenfit.pipeline.scene_loader import load_scene\n"
        "[s.get_stage(n) for n in s.STAGE_NAMES]\n"
        "heavy = ['matplotlib', 'jinja2', 'emcee', 'lmfit', 'ogdenfit.simulation.chain', "
        "'ogdenfit.simulation.driver', 'ogdenfit.sampling.sampler', 'tqdm', 'pandas', 'pint']\n"
        "print(json.dumps([m for m in heavy if m in sys.modules]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == []


def test_reading_a_scene_with_quantities_imports_no_heavy_module():
    # a scene's quantities ('10 mm') need pint, not the data loaders' pandas
    code = (
        "import json, sys\n"
        "from ogdenfit.pipeline.scene_loader import load_scene\n"
        "from ogdenfit.pipeline.scene_loader import bundled_scene_path\n"
        f"load_scene(bundled_scene_path({'chain3'!r}))\n"
        "heavy = ['matplotlib', 'jinja2', 'emcee', 'lmfit', 'ogdenfit.simulation.driver', "
        "'ogdenfit.sampling.sampler', 'tqdm', 'pandas']\n"
        "print(json.dumps([m for m in heavy if m in sys.modules]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == []


@pytest.mark.parametrize("name", bundled_scenes())
def test_every_bundled_scene_validates(name):
    scene = load_scene(bundled_scene_path(name))
    assert scene.stage_names[-1] == "provenance"
    assert scene.title


# ---------------------------------------------------------------------------- stage tables
CHAIN = (
    CHAMBER
    + """
[simulate]
chambers = 2
tube = { length = "0.4 m", radius = "1.5 mm" }
fluid = "glycerol"
protocol = [{ inflow = "0.06 mL/min", until_stretch = 3.0 }, { hold = "1 h" }]
"""
)


def test_simulate_table_reads_units_and_protocol_forms(tmp_path):
    text = CHAIN.replace(
        'protocol = [{ inflow = "0.06 mL/min", until_stretch = 3.0 }, { hold = "1 h" }]',
        'protocol = [{ inflow = "0.06 mL/min", until_stretch = 3.0 }, { hold = "1 h" },\n'
        '  { ramp = ["0 mL/min", "1 g/min"], duration = "2 min" },\n'
        '  { inflow = "-1 mL/min", until_volume = "50 mL" }, { inflow = 0, duration = 5 }]',
    ).replace('ramp = ["0 mL/min", "1 g/min"]', 'ramp = ["0 g/min", "1 g/min"]')
    cfg = load_scene(write(tmp_path, text)).configs["simulate"]
    assert (cfg.n, cfg.tubes, cfg.viscosity, cfg.density) == (2, ((0.4, 1.5e-3),), 1.2, 1260.0)
    kinds = [s.kind for s in cfg.protocol]
    assert kinds == ["until_stretch", "hold", "ramp", "until_volume", "step"]
    assert math.isclose(cfg.protocol[0].rate, 1e-9, rel_tol=1e-12)  # 0.06 mL/min
    assert cfg.protocol[1].duration == 3600.0
    ramp = cfg.protocol[2]
    assert ramp.basis == "mass" and math.isclose(ramp.end_rate, 1e-3 / 60, rel_tol=1e-12)
    assert math.isclose(cfg.protocol[3].target, 50e-6, rel_tol=1e-12)


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ("chambers = 2", "chambers = 0", "[simulate] chambers = 0: must be >= 1"),
        ('fluid = "glycerol"', 'fluid = "honey"', "fluid = 'honey': expected \"glycerol\""),
        (
            'fluid = "glycerol"',
            'fluid = { viscosity = "1 Pa" }',
            "[simulate.fluid] viscosity = '1 Pa': is a pressure, but a viscosity is expected",
        ),
        ('radius = "1.5 mm"', 'radius = "-1.5 mm"', "[simulate.tube] radius = '-1.5 mm'"),
        ('{ hold = "1 h" }', '{ hold = "1 h", ramp = [0, 1], duration = 3 }', "give only one of"),
        ('{ hold = "1 h" }', '{ inflow = "1 mL/min" }', "missing required key 'duration'"),
        ('{ hold = "1 h" }', '{ inflow = "1 mL" }', "expected a volume flow"),
        ('{ hold = "1 h" }', "{ inflow = 0, until_stretch = 2 }", "must be non-zero"),
        (
            '{ hold = "1 h" }',
            '{ hold = "1 h", durtion = 3 }',
            "unknown key 'durtion'; did you mean 'duration'?",
        ),
        ("chambers = 2", "chambers = 2\nasymmetry = [0.0]", "asymmetry = [0.0]: expected 2 values"),
        ("chambers = 2", 'chambers = 2\nmethod = "rk45"', "did you mean 'RK45'"),
    ],
)
def test_simulate_table_errors(tmp_path, old, new, fragment):
    assert old in CHAIN
    msg = error_of(tmp_path, CHAIN.replace(old, new))
    assert fragment in msg, msg


def test_stage_dependencies_are_named(tmp_path):
    msg = error_of(tmp_path, CHAIN.replace(CHAMBER, ""))
    assert "[simulate] needs a [chamber] table (the chain is made of copies" in msg
    msg = error_of(tmp_path, '[chamber]\nlaw = "calibrated"\n')
    assert '[chamber] needs a [calibrate] table (law = "calibrated"' in msg
    msg = error_of(tmp_path, CHAMBER + '[calibrate]\nlaws = ["ogden3"]\n')
    assert "[calibrate] needs a [data] table" in msg
    msg = error_of(tmp_path, CHAMBER + "[workprecision]\n")
    assert "[workprecision] needs a [simulate] table" in msg


def test_calibrate_and_workprecision_tables(tmp_path):
    data = '[data]\ndataset = "treloar1944"\n'
    msg = error_of(tmp_path, data + '[calibrate]\nlaws = ["ogden3", "gnet"]\n')
    assert "unknown law 'gnet' in the list; did you mean 'gent'" in msg
    msg = error_of(tmp_path, data + '[calibrate]\nlaws = ["ogden3", "ogden"]\n')
    assert "listed twice" in msg  # "ogden" is the registry's alias of ogden3
    msg = error_of(tmp_path, data + '[calibrate]\nlaws = ["gent"]\nasymmetry = "yes"\n')
    assert "asymmetry = 'yes': must be true, false or \"auto\"" in msg
    cfg = load_scene(
        write(tmp_path, data + '[calibrate]\nlaws = ["Mooney_Rivlin"]\nfixed = { c01 = 0 }\n')
    ).configs["calibrate"]
    assert cfg.laws == ("mooney-rivlin",) and dict(cfg.options)["fixed"] == (("c01", 0.0),)
    msg = error_of(tmp_path, CHAIN + "[workprecision]\nrtols = [1e-4]\nreference_rtol = 1e-4\n")
    assert "reference_rtol = 0.0001: must be tighter than the smallest rtol" in msg
    cfg = load_scene(write(tmp_path, CHAIN + "[workprecision]\nrtols = [1e-6, 1e-3]\n"))
    assert cfg.configs["workprecision"].rtols == (1e-3, 1e-6)  # loose to tight


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("chamber = 3\n", "scene.toml: [chamber] = 3: must be a table"),
        ('[[chamber]]\nlaw = "gent"\n', "scene.toml: [chamber] = [{'law': 'gent'}]: must be a"),
        ("scene = 'x'\n" + CHAMBER, "scene.toml: [scene] = 'x': must be a table"),
    ],
)
def test_a_stage_table_that_is_not_a_table(tmp_path, text, message):
    assert error_of(tmp_path, text).startswith(message)


def test_short_keys_get_close_matches_too(tmp_path):
    text = CHAMBER.replace('"ogden3"', '"gent"') + "params = { mu = 4e5, jn = 30 }\n"
    msg = error_of(tmp_path, text)
    assert "[chamber.params]: unknown key 'jn'; did you mean 'jm'? (known keys: mu, jm)" in msg


def test_range_messages_read_well(tmp_path):
    msg = error_of(tmp_path, "[scene]\nseed = 99999999999999999999\n" + CHAMBER)
    assert msg.endswith("seed = 99999999999999999999: must be <= 9223372036854775807")
    text = CHAMBER.replace('"ogden3"', '"gent"') + 'params = { mu = 4e5, jm = "20 mm" }\n'
    msg = error_of(tmp_path, text)
    assert msg.endswith("jm = '20 mm': is a length, but a plain number is expected")
