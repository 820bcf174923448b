"""numba imported only when a kernel needs it; kernels as named entry points."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ogdenfit.integrate import jit

pytest.importorskip("numba")


def _run(code: str, **env: str) -> dict:
    full = {**os.environ, **env}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=full, timeout=600
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_defining_every_kernel_imports_no_numba_and_calling_one_does():
    code = (
        "import json, sys\n"
        "from ogdenfit.simulation import chain_kernel, event_kernels, stability_roots\n"
        "from ogdenfit.simulation import law_kernels\n"
        "from ogdenfit.integrate import dense_compiled, rodas4, rodas5\n"
        "k = chain_kernel.compiled_kernel('rodas4')\n"
        "chain_kernel.compiled_kernel('rodas5'); event_kernels._stability_kernels()\n"
        "stability_roots._kernels()\n"
        "before = 'numba' in sys.modules\n"
        "import numpy as np\n"
        "t = np.array([0.0, 1.0]); y = np.array([[1.0], [3.0]]); h = np.zeros((1, 1))\n"
        "out = dense_compiled.dense_at(t, y, h, h, np.array([0.25, 0.5]))\n"
        "print(json.dumps({'before': before, 'after': 'numba' in sys.modules,\n"
        "                  'out': out.ravel().tolist(), 'name': k.name}))\n"
    )
    res = _run(code, OGDENFIT_AOT="0")
    assert res["before"] is False  # defining kernels (and jitable helpers) imports nothing
    assert res["after"] is True  # the first call compiles (or loads) through numba
    assert res["out"] == [1.5, 2.0]  # linear between 1 and 3 (h = 0)
    assert res["name"] == "ogdenfit.simulation.chain_kernel.chain_piece_kernel.rodas4"


def test_jitable_defined_before_activation_is_compiled_into_a_kernel():
    @jit.jitable
    def cube(x):
        return x * x * x

    @jit.jitable(inline="always")
    def apply(f, x):
        return f(x) + 1.0

    def kern(a):
        s = 0.0
        for v in a:
            s += apply(cube, v)
        return s

    k = jit.njit(kern)
    assert k(np.array([1.0, 2.0])) == 11.0  # (1 + 1) + (8 + 1)
    assert "kern" in repr(k) and not k.cache
    assert k.dispatcher.signatures  # numba compiled it: a real dispatcher behind the kernel
    assert cube(3.0) == 27.0  # called from Python it stays the plain function


def test_a_cached_kernel_built_in_a_closure_needs_a_stable_name():
    def make():
        def inner(x):
            return x

        return inner

    with pytest.raises(ValueError, match="stable name"):
        jit.njit(cache=True)(make())
    named = jit.njit(cache=True, name="tests.integrate.test_jit.inner")(make())
    assert jit.REGISTRY["tests.integrate.test_jit.inner"] is named
    del jit.REGISTRY["tests.integrate.test_jit.inner"]


def test_the_simulators_kernels_are_registered_by_name(paper_chain):
    import ogdenfit as of

    of.simulate(paper_chain(2), of.Protocol.steps([(1e-8, 6e4), (-1e-8, 5.9e4)]))
    names = set(jit.REGISTRY)
    for expected in (
        "ogdenfit.simulation.chain_kernel.chain_piece_kernel.rodas4",
        "ogdenfit.integrate.dense_compiled.dense_at",
        "ogdenfit.simulation.event_kernels.threshold_crossings",
        "ogdenfit.simulation.stability_roots.screened_samples",
        "ogdenfit.simulation.stability_roots.stability_crossings",
    ):
        assert expected in names
