"""``of.simulate`` is callable and is the module, whatever was imported first."""

import importlib
import inspect
import pickle
import subprocess
import sys
import textwrap
import warnings

import pytest

import ogdenfit as of

# a tiny run (one chamber, numpy kernel: no compilation in the child process); it imports
# nothing itself, so each order below decides what is imported first
RUN = textwrap.dedent(
    """
    def run(sim):
        of = sys.modules["ogdenfit"]
        law = of.NeoHookean(mu=4e5)
        tr = sim(of.Chain([of.Chamber(law, r0=0.01, d0=3e-4)]),
                 of.Protocol.steps([(1e-9, 100.0)]), jit=False)
        assert type(tr).__module__ == "ogdenfit.simulate", type(tr)
        assert type(tr).__name__ == "Trajectory", type(tr)
        assert abs(tr.frame.volume_1.iloc[-1] - (tr.chain.volume0[0] + 1e-7)) < 1e-15
    """
)

ORDERS = {
    "package first, then the submodule as a name": """
        import ogdenfit as of
        run(of.simulate)
        import ogdenfit.simulate as sim
        from ogdenfit.simulate import Trajectory
        assert sim.Trajectory is Trajectory and sim.ChainODE is not None
        run(sim)
        run(of.simulate)
    """,
    "a name from the submodule first": """
        from ogdenfit.simulate import Trajectory
        import ogdenfit as of
        run(of.simulate)
        assert of.simulate.Trajectory is Trajectory and of.Trajectory is Trajectory
        from ogdenfit import simulate
        run(simulate)
    """,
    "the submodule imported first": """
        import ogdenfit.simulate
        import ogdenfit as of
        from ogdenfit.simulate import Trajectory, simulate
        run(ogdenfit.simulate)
        run(simulate)
        assert ogdenfit.simulate.METHODS[0] == "rodas4"
    """,
    "of.Trajectory first": """
        import ogdenfit as of
        Trajectory = of.Trajectory
        run(of.simulate)
        from ogdenfit.simulate import simulate
        run(simulate)
        assert of.simulate.default_tolerance is not None
    """,
}


@pytest.mark.parametrize("order", list(ORDERS))
def test_simulate_is_callable_and_has_the_module_names_in_any_import_order(order):
    code = "import sys\n" + RUN + textwrap.dedent(ORDERS[order])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_signature_doc_and_pickle_are_the_functions():
    module = importlib.import_module("ogdenfit.simulate")
    fn = module.simulate
    # of.simulate is the module or the function (import order): both have its signature
    for obj in (of.simulate, module, fn):
        params = list(inspect.signature(obj).parameters)
        assert params[:2] == ["chain", "protocol"] and "method" in params and "jit" in params
        assert obj.Trajectory is module.Trajectory
        with pytest.raises(AttributeError, match="no_such_name"):
            obj.no_such_name  # noqa: B018
    assert fn.__doc__.startswith("Simulate a chain") and fn.__name__ == "simulate"
    assert pickle.loads(pickle.dumps(fn)) is fn


def test_warnings_point_at_the_callers_line():
    law = of.Ogden(mu=[0.63e6, 0.0012e6, -0.01e6], alpha=[1.3, 5.0, -2.0])
    ch = of.Chamber(law, r0=0.01, d0=3e-4)
    chain = of.Chain([ch, ch], tubes=of.Tube(0.4, 1.5e-3), fluid=of.Fluid(1.2, 1260.0))
    module = importlib.import_module("ogdenfit.simulate")
    for fn in (of.simulate, module):
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            fn(chain, of.Protocol.steps([(3e-9, 3e3), (-3e-9, 6e3)]), jit=False)
        assert rec and all(w.filename == __file__ for w in rec), [w.filename for w in rec]
