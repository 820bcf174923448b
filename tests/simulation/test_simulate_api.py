"""``of.simulate`` is the function, whatever was imported first; no module shares its name."""

import inspect
import pickle
import subprocess
import sys
import textwrap
import types
import warnings

import pytest

import ogdenfit as of
from ogdenfit.simulation import driver

# a tiny run (one chamber, numpy kernel: no compilation in the child process); it imports
# nothing itself, so each order below decides what is imported first
RUN = textwrap.dedent(
    """
    import types
    def run(sim):
        assert isinstance(sim, types.FunctionType), type(sim)
        of = sys.modules["ogdenfit"]
        law = of.NeoHookean(mu=4e5)
        tr = sim(of.Chain([of.Chamber(law, r0=0.01, d0=3e-4)]),
                 of.Protocol.steps([(1e-9, 100.0)]), jit=False)
        assert type(tr).__module__ == "ogdenfit.simulation.trajectory", type(tr)
        assert type(tr).__name__ == "Trajectory", type(tr)
        assert abs(tr.frame.volume_1.iloc[-1] - (tr.chain.volume0[0] + 1e-7)) < 1e-15
    """
)

ORDERS = {
    "package first, then the submodule": """
        import ogdenfit as of
        run(of.simulate)
        import ogdenfit.simulation.driver as sim
        run(sim.simulate)
        run(of.simulate)
        assert of.simulate is sim.simulate
    """,
    "a name from the submodule first": """
        from ogdenfit.simulation.trajectory import Trajectory
        import ogdenfit as of
        run(of.simulate)
        assert of.Trajectory is Trajectory
        from ogdenfit import simulate
        run(simulate)
    """,
    "the submodule imported first": """
        import ogdenfit.simulation.driver
        import ogdenfit as of
        from ogdenfit.simulation.driver import simulate
        run(simulate)
        run(of.simulate)
        assert ogdenfit.simulation.driver.METHODS[0] == "rodas4"
    """,
    "of.Trajectory first": """
        import ogdenfit as of
        Trajectory = of.Trajectory
        run(of.simulate)
        from ogdenfit.simulation.driver import simulate
        run(simulate)
        assert simulate is of.simulate
    """,
}


@pytest.mark.parametrize("order", list(ORDERS))
def test_simulate_is_the_function_in_any_import_order(order):
    code = "import sys\n" + RUN + textwrap.dedent(ORDERS[order])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_signature_doc_and_pickle_are_the_functions():
    fn = of.simulate
    assert fn is driver.simulate and isinstance(fn, types.FunctionType)
    params = list(inspect.signature(fn).parameters)
    assert params[:2] == ["chain", "protocol"] and "method" in params and "jit" in params
    assert fn.__doc__.startswith("Simulate a chain") and fn.__name__ == "simulate"
    assert pickle.loads(pickle.dumps(fn)) is fn
    with pytest.raises(TypeError, match="not callable"):
        driver(None, None)  # the module is only a module


def test_warnings_point_at_the_callers_line(paper_chamber, paper_tube, glycerol):
    chain = of.Chain([paper_chamber] * 2, tubes=paper_tube, fluid=glycerol)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        of.simulate(chain, of.Protocol.steps([(3e-9, 3e3), (-3e-9, 6e3)]), jit=False)
    assert rec and all(w.filename == __file__ for w in rec), [w.filename for w in rec]
