"""The benchmark harnesses still run, and use only public or documented ogdenfit names.

Every ``benchmarks/*.py`` that is a harness (a name without a leading underscore; the
``_helpers`` are imported by them) runs once with ``--tiny`` in a fresh interpreter: its whole
code path at a smoke-test size, in seconds. The scripts are found by globbing, so a new
harness without a tiny mode fails here (argparse refuses the flag, exit 2). A run must exit
0, print what shows it did its work (:data:`EXPECT`), finish within :data:`TIMEOUT` and
leave the repository's ``benchmarks/`` and ``reports/`` as they were (tiny runs write into a
temporary directory or to stdout).

The static check: no benchmark file imports or names an ``ogdenfit`` module or attribute
whose name starts with an underscore (dunders such as ``__version__`` are fine; also
``getattr(module, "_x")`` and ``mock.patch.object(module, "_x", ...)``, and such paths in code
strings), nor loads a module from a file path (a copied package source).
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCHMARKS = ROOT / "benchmarks"
HARNESSES = sorted(p for p in BENCHMARKS.glob("*.py") if not p.name.startswith("_"))
#: seconds per tiny run; they take ~3-9 s, but a cold numba cache compiles the chain's kernel
#: first (~10 s), and the machine may be shared
TIMEOUT = 240
#: what each harness's tiny output must contain (stdout and stderr together)
EXPECT = {
    "bench_first_call.py": r"same transitions in every process: yes",
    "bench_fit_jacobian.py": r"\| whole of\.fit \(2 starts\) \| analytic \|",
    "bench_robust_bands.py": r"\| balloons ogden2 \(sigma\) \| huber \(given scale\) \|",
    "bench_sampling.py": r"\| emcee run, 36 walkers x 20 steps \|",
    "bench_scaling.py": r"\| family \| 3 \|",
    "bench_simulate_speed.py": r"rodas4 numba \(default\) .* sequence ok",
    "bench_versions.py": r"\| kernel N=2 \| s per chamber and step",
    "lag_margin.py": r"wrote \S+lag_margin\.\{md,csv\}",
    "stability_suite.py": r"\b(\d+) of \1 cases pass",
    "work_precision.py": r"N2-short reference: 00 01",
}
#: ``ogdenfit.x._private`` or ``ogdenfit._private`` written anywhere (also in code strings)
PRIVATE_PATH = re.compile(r"\bogdenfit(?:\.\w+)*\._(?!_)\w*")


def _watched() -> dict[str, tuple[int, int]]:
    """(mtime, size) of every file a harness might write into by mistake."""
    out = {}
    for top in (BENCHMARKS, ROOT / "reports"):
        for p in top.rglob("*"):
            if p.is_file() and "__pycache__" not in p.parts:
                st = p.stat()
                out[str(p.relative_to(ROOT))] = (st.st_mtime_ns, st.st_size)
    return out


def test_the_harnesses_are_found():
    names = {p.name for p in HARNESSES}
    assert {"bench_versions.py", "work_precision.py", "stability_suite.py"} <= names
    assert not any(n.startswith("_") for n in names)


@pytest.mark.parametrize("script", HARNESSES, ids=lambda p: p.stem)
def test_harness_runs_in_tiny_mode(script, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="ignore")
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, "1")  # the suite runs beside it on the other core(s)
    # the tests' ogdenfit (pytest's pythonpath puts src first): the same in the child
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT / "src"), *filter(None, [os.environ.get("PYTHONPATH")])]
    )
    before = _watched()
    proc = subprocess.run(
        [sys.executable, str(script), "--tiny"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"{script.name} --tiny exited {proc.returncode}:\n{output[-4000:]}"
    pattern = EXPECT.get(script.name)
    if pattern is not None:
        assert re.search(pattern, output), f"{script.name}: no {pattern!r} in:\n{output[-4000:]}"
    changed = sorted(k for k, v in _watched().items() if before.get(k) != v)
    assert not changed, f"{script.name} --tiny wrote into the repository: {changed}"


def _from_ogdenfit(node: ast.AST) -> bool:
    if isinstance(node, ast.Import):
        return any(a.name.split(".")[0] == "ogdenfit" for a in node.names)
    return isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "ogdenfit"


def _imports(tree: ast.AST) -> tuple[list[str], set[str]]:
    """The dotted names imported from ogdenfit (``from a.b import c``: ``a.b.c``) and the
    local names they are bound to."""
    names, bound = [], set()
    for node in ast.walk(tree):
        if not _from_ogdenfit(node):
            continue
        for a in node.names:
            if isinstance(node, ast.Import):
                names.append(a.name)
                bound.add(a.asname or a.name.split(".")[0])
            else:
                names.append(f"{node.module}.{a.name}")
                bound.add(a.asname or a.name)
    return names, bound


def _dotted(node: ast.AST) -> str | None:
    """``a.b.c`` for an attribute chain on a plain name, else None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return ".".join([node.id, *reversed(parts)])


def _private(dotted: str) -> bool:
    return any(part.startswith("_") and not part.endswith("__") for part in dotted.split("."))


@pytest.mark.parametrize("path", sorted(BENCHMARKS.glob("*.py")), ids=lambda p: p.stem)
def test_benchmark_uses_no_private_ogdenfit_name(path):
    text = path.read_text()
    tree = ast.parse(text)
    names, bound = _imports(tree)
    private = [n for n in names if _private(n)]
    private += PRIVATE_PATH.findall(text)
    for node in ast.walk(tree):
        dotted = _dotted(node) if isinstance(node, ast.Attribute) else None
        if dotted and dotted.split(".")[0] in bound and _private(dotted.partition(".")[2]):
            private.append(dotted)
        if isinstance(node, ast.Call):  # getattr(mod, "_x"), mock.patch.object(mod, "_x", ...)
            args = [_dotted(a) if isinstance(a, ast.Name | ast.Attribute) else a for a in node.args]
            for obj, attr in zip(args, args[1:], strict=False):
                if (
                    isinstance(obj, str)
                    and obj.split(".")[0] in bound
                    and isinstance(attr, ast.Constant)
                    and isinstance(attr.value, str)
                    and _private(attr.value)
                ):
                    private.append(f"{obj}.{attr.value}")
    assert not private, f"{path.name} uses private ogdenfit names: {sorted(set(private))}"
    assert "spec_from_file_location" not in text, f"{path.name} loads a module from a file"
