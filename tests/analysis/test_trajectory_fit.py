"""fit_trajectory on the bundled recordings (independent truth: scipy Radau at rtol 1e-10):
from a chain 50 %+ off (every c = 0, the viscosity doubled) the truth lies inside the 95 %
intervals; the (1 + c, viscosity) scale degeneracy is flagged without a reference chamber or
pressures; bad arguments say which argument is wrong. chain5_slow (6 free parameters, ~20 s)
runs in benchmarks/bench_trajectory_fit.py."""

import pickle

import numpy as np
import pytest

import ogdenfit as of
from testkit.recordings import truth_chain, truth_of


def rough(chain):
    """The chain with every c = 0 and the viscosity doubled (the truth's c2 = 0.3 is then
    100 % off in 1 + c's excess, the viscosity 100 % off)."""
    chambers = [of.Chamber(ch.law, r0=ch.r0, d0=ch.d0, c=0.0) for ch in chain.chambers]
    fluid = of.Fluid(2 * chain.fluid.viscosity, chain.fluid.density)
    return of.Chain(chambers, tubes=chain.tubes, fluid=fluid)


@pytest.fixture(scope="module")
def fits():
    return {}


def fitted(fits, name, free):
    key = (name, tuple(free))
    if key not in fits:
        truth = truth_of(name)
        rec = of.datasets.load(name)  # the camera file's radii need the registry's r0
        fits[key] = (truth, rec, of.fit_trajectory(rough(truth_chain(truth)), rec, free=free))
    return fits[key]


CASES = [
    ("chain2_slow", ["c", "viscosity"]),
    ("chain3_asym", ["c", "viscosity"]),
    ("chain3_camera", ["c", "viscosity", "offset"]),
]


@pytest.mark.parametrize(("name", "free"), CASES)
def test_truth_inside_the_95_percent_intervals_from_a_rough_start(fits, name, free):
    truth, rec, fit = fitted(fits, name, free)
    assert fit.success
    want = {f"c{i + 1}": ch["c"] for i, ch in enumerate(truth["chambers"])}
    want["viscosity"] = truth["fluid"]["viscosity_Pa_s"]
    want["offset"] = truth.get("clock_offset_s", 0.0)
    for k in fit.names:
        if k == "pump_volume":
            continue
        lo, hi = fit.intervals[k]
        assert lo <= want[k] <= hi, (k, want[k], fit.intervals[k])
        assert fit.stderr[k] > 0
    # the start was rough: c = 0 (the truth's c2 is 0.3) and twice the viscosity
    assert "c1" not in fit.names  # reference chamber 1 held
    assert fit.reference == 1 and "chamber 1" in fit.tie_breaker
    # the fit explains the recording to its noise and says nothing is unidentified
    assert fit.redchi < 1.2
    assert fit.identifiability == ()
    assert not fit.degenerate
    assert fit.trajectory.states() == truth["states"]
    assert fit.chain.chambers[1].c == pytest.approx(fit.params["c2"])


def test_camera_offset_interval_is_honest(fits):
    """The camera clock starts 120 s after the pump: a small offset against 5000 s frame
    gaps. Its interval must hold 120 s and not pretend to second precision."""
    _, _, fit = fitted(fits, "chain3_camera", CASES[2][1])
    lo, hi = fit.intervals["offset"]
    assert lo <= 120.0 <= hi
    assert fit.stderr["offset"] > 10.0


def test_pump_switches_inside_frame_gaps_are_one_fitted_volume(fits):
    """Every bundled recording switches inflate -> hold -> deflate inside frame gaps; the
    pumped volume after them is one nuisance parameter, inside the range the gaps allow,
    and the truth's (switches at the protocol's times) lies within a few of its errors."""
    truth, rec, fit = fitted(fits, "chain3_asym", CASES[1][1])
    assert "pump_volume" in fit.names
    sw = of.analysis.trajectory_pump.pump_switches(rec)
    assert len(sw) == 2
    t_true = [p["t1_s"] - rec.time[0] for p in truth["protocol"][:-1]]
    true_volume = sum(
        (s.before - s.after) * (t - 0.5 * (s.low + s.high)) for s, t in zip(sw, t_true, strict=True)
    )
    half = 0.5 * sum((s.before - s.after) * (s.high - s.low) for s in sw)
    v = fit.params["pump_volume"]
    assert abs(v) < half
    assert abs(v - true_volume) < 5 * fit.stderr["pump_volume"]
    assert any("pump_volume" in n for n in fit.notes)


def test_start_from_the_rough_chain_reaches_the_data_starts_minimum(fits):
    """start='chain' (c = 0, twice the viscosity, not the data's starting values) ends in
    the same minimum. (On chain3_asym it ends with the snaps in another order, chi^2 1e7,
    and the fit restarts from the data: benchmarks/bench_trajectory_fit.py.)"""
    truth = truth_of("chain2_slow")
    rec = of.datasets.load("chain2_slow")
    fit = of.fit_trajectory(rough(truth_chain(truth)), rec, start="chain")
    _, _, ref = fitted(fits, "chain2_slow", CASES[0][1])
    assert fit.start["viscosity"] == pytest.approx(2.4)
    lo, hi = fit.intervals["viscosity"]
    assert lo <= 1.2 <= hi
    assert fit.redchi == pytest.approx(ref.redchi, rel=1e-4)
    assert fit.trajectory.states() == truth["states"]


@pytest.mark.filterwarnings("ignore:fit_trajectory did not converge")
def test_the_scale_degeneracy_is_flagged_without_reference_or_pressure():
    """Every (1 + c_i) and the viscosity times one factor k: the stretches do not change.
    With reference=None and pressure=False nothing fixes k: flagged, and the interval of
    the viscosity is wide, not a tiny stderr."""
    truth = truth_of("chain2_slow")
    rec = of.datasets.load("chain2_slow")
    fit = of.fit_trajectory(
        truth_chain(truth),
        rec,
        free=["c", "viscosity"],
        reference=None,
        pressure=False,
        start="chain",
        max_nfev=5,
    )
    assert fit.names[:3] == ("c1", "c2", "viscosity")
    assert fit.degenerate
    assert any(f.startswith("scale degeneracy") for f in fit.identifiability)
    assert "only ratios are identified" in fit.tie_breaker
    lo, hi = fit.intervals["viscosity"]
    assert hi / lo > 10


def test_pressures_fix_the_scale_without_a_reference(fits):
    """With the recorded pressures the same free set is identified (no flag), and the
    truth (c1 = c2 = 0, 1.2 Pa s) lies inside the intervals."""
    truth = truth_of("chain2_slow")
    rec = of.datasets.load("chain2_slow")
    fit = of.fit_trajectory(truth_chain(truth), rec, free=["c", "viscosity"], reference=None)
    assert not any(f.startswith("scale degeneracy") for f in fit.identifiability)
    assert "pressures" in fit.tie_breaker
    for k, v in (("c1", 0.0), ("c2", 0.0), ("viscosity", 1.2)):
        lo, hi = fit.intervals[k]
        assert lo <= v <= hi


def test_the_model_pickles_with_the_same_residual(fits):
    _, _, fit = fitted(fits, "chain2_slow", CASES[0][1])
    model = pickle.loads(pickle.dumps(fit.model))
    assert model.size == fit.model.size == fit.n_residuals
    assert model.pmap.names == fit.names
    np.testing.assert_allclose(model.residual(fit.theta), fit.model.residual(fit.theta))
    r = fit.model.residual(fit.theta)
    assert float(r @ r) == pytest.approx(fit.chi2, rel=1e-9)


def test_the_report_names_every_parameter_and_the_tie_breaker(fits):
    _, _, fit = fitted(fits, "chain2_slow", CASES[0][1])
    text = fit.report()
    for k in fit.names:
        assert k in text
    assert "chamber 1's c is held" in text
    assert "redchi" in repr(fit)


# ------------------------------------------------------------------ bad inputs
@pytest.fixture(scope="module")
def small():
    truth = truth_of("chain2_slow")
    return truth_chain(truth), of.datasets.load("chain2_slow")


def test_unknown_free_name_says_the_closest_valid(small):
    chain, rec = small
    with pytest.raises(ValueError, match=r"free names 'viscosty'.*did you mean 'viscosity'"):
        of.fit_trajectory(chain, rec, free=["c", "viscosty"])
    with pytest.raises(ValueError, match=r"free names 'c3', but the chain has chambers 1..2"):
        of.fit_trajectory(chain, rec, free=["c3"])
    with pytest.raises(ValueError, match=r"reference chamber"):
        of.fit_trajectory(chain, rec, free=["c1"])


def test_chamber_count_mismatch_names_both_counts(small):
    chain, _ = small
    rec3 = of.datasets.load("chain3_asym")
    with pytest.raises(ValueError, match=r"recording has 3 chambers but the chain has 2"):
        of.fit_trajectory(chain, rec3)


@pytest.mark.parametrize(
    ("noise", "match"),
    [
        (-0.01, r"noise\['stretch'\] must be finite and > 0"),
        ([0.01, 0.01, 0.01], r"noise\['stretch'\] must be a number, one per chamber \(2\)"),
        ({"stretch": 0.01, "pres": 50.0}, r"noise keys must be 'stretch' and/or 'pressure'"),
        ({"pressure": float("nan")}, r"noise\['pressure'\] must be finite and > 0"),
    ],
)
def test_bad_noise_names_the_argument(small, noise, match):
    chain, rec = small
    with pytest.raises(ValueError, match=match):
        of.fit_trajectory(chain, rec, noise=noise)


def test_other_bad_arguments(small):
    chain, rec = small
    with pytest.raises(ValueError, match=r"chain must be a Chain"):
        of.fit_trajectory("chain", rec)
    with pytest.raises(ValueError, match=r"reference must be a chamber number 1..2"):
        of.fit_trajectory(chain, rec, reference=3)
    with pytest.raises(ValueError, match=r"pump_switches must be 'auto', 'fit' or"):
        of.fit_trajectory(chain, rec, pump_switches="middle")
    with pytest.raises(ValueError, match=r"start names 'visc'.*did you mean 'viscosity'"):
        of.fit_trajectory(chain, rec, start={"visc": 1.0})
    with pytest.raises(ValueError, match=r"viscosity and every tube's resistance"):
        of.fit_trajectory(chain, rec, free=["viscosity", "resistance"])


def test_per_tube_resistances_from_the_rough_chain():
    """The rough chain's viscosity is doubled and held: each tube's resistance factor must
    come out 1/2 (the truth's resistances), inside its 95 % interval."""
    truth = truth_of("chain3_asym")
    rec = of.datasets.load("chain3_asym")
    fit = of.fit_trajectory(rough(truth_chain(truth)), rec, free=["c", "resistance"])
    assert fit.names[:4] == ("c2", "c3", "resistance_1", "resistance_2")
    for k, v in (("c2", 0.3), ("c3", 0.0), ("resistance_1", 0.5), ("resistance_2", 0.5)):
        lo, hi = fit.intervals[k]
        assert lo <= v <= hi, (k, fit.intervals[k])
    np.testing.assert_allclose(
        fit.chain.resistances, truth_chain(truth).resistances, rtol=5 * fit.stderr["resistance_1"]
    )


def test_a_prior_fixes_the_scale_without_reference_or_pressure():
    """reference=None, no pressures: a Gaussian prior on the viscosity (1.2 +- 0.01 Pa s)
    fixes the scale; then the c are identified and the truth is inside."""
    truth = truth_of("chain2_slow")
    rec = of.datasets.load("chain2_slow")
    fit = of.fit_trajectory(
        rough(truth_chain(truth)),
        rec,
        free=["c", "viscosity"],
        reference=None,
        pressure=False,
        prior={"viscosity": (1.2, 0.01)},
    )
    assert "the prior" in fit.tie_breaker
    assert not any(f.startswith("scale degeneracy") for f in fit.identifiability)
    for k, v in (("c1", 0.0), ("c2", 0.0), ("viscosity", 1.2)):
        lo, hi = fit.intervals[k]
        assert lo <= v <= hi, (k, fit.intervals[k])
    assert fit.stderr["viscosity"] < 0.0105  # the prior's sd, sharpened a little at most


def test_a_calibration_covariance_enters_as_a_prior_on_the_law():
    """A balloon calibration of the truth's law with 2 % sd on every parameter (its
    FittedModel's names, values, covariance and law): mu_1 freed with it stays inside its
    interval around the truth and is no less certain than the calibration alone."""
    import types

    truth = truth_of("chain3_asym")
    rec = of.datasets.load("chain3_asym")
    law = of.laws.from_dict(truth["law"])
    values = np.asarray(law.to_vector(), dtype=float)
    calibration = types.SimpleNamespace(
        names=tuple(law.param_names),
        values=values,
        covariance=np.diag((0.02 * np.abs(values)) ** 2),
        law=law,
    )
    fit = of.fit_trajectory(
        rough(truth_chain(truth)), rec, free=["c", "viscosity", "mu_1"], prior=calibration
    )
    assert "balloon calibration" in fit.prior and "mu_1" in fit.prior
    assert fit.n_residuals == fit.model.n_stretch + fit.model.n_pressure + 1
    lo, hi = fit.intervals["mu_1"]
    assert lo <= truth["law"]["params"]["mu_1"] <= hi
    assert fit.stderr["mu_1"] <= 0.02 * values[0]
    for k, v in (("c2", 0.3), ("viscosity", 1.2)):
        lo, hi = fit.intervals[k]
        assert lo <= v <= hi, (k, fit.intervals[k])
    with pytest.raises(ValueError, match=r"none is free; add 'law'"):
        of.fit_trajectory(rough(truth_chain(truth)), rec, free=["c"], prior=calibration)
