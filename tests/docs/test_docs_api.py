"""The API pages follow the code.

The package pages are generated when the site is built (``docs/_ext/api_pages.py``, a MkDocs
hook: one ``::: ogdenfit.module`` directive per module of the source tree, rendered by
mkdocstrings); the hand-written index ``docs/api/index.md`` lists the public names. These
checks run without MkDocs: every module lands on exactly one page, and the index lists
exactly ``ogdenfit.__all__``, each linked to where it is defined.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import sys
from pathlib import Path

import pytest

import ogdenfit

ROOT = Path(__file__).resolve().parents[2]
API_INDEX = ROOT / "docs" / "api" / "index.md"
SOURCE = Path(ogdenfit.__file__).resolve().parent

#: ``[`of.fit`][ogdenfit.fitting.least_squares.fit]`` in the API index
PUBLIC_LINK = re.compile(r"\[`of\.(?P<name>\w+)`\]\[(?P<target>[\w.]+)\]")


def _hook():
    name = "ogdenfit_docs_api_pages"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "docs/_ext/api_pages.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses look their module up there
        spec.loader.exec_module(module)
    return sys.modules[name]


def test_every_module_is_on_exactly_one_api_page():
    hook = _hook()
    names = hook.modules(SOURCE)
    assert "fitting.least_squares" in names and "simulation.driver" in names
    assert not any(n.startswith("_") or "._" in n for n in names)
    placed = [m for _, mods in hook.pages(names) for m in mods]
    assert sorted(placed) == sorted(names)


def test_a_new_package_gets_a_page_of_its_own():
    hook = _hook()
    pages = hook.pages(["laws", "laws.ogden", "analysis.equilibria", "analysis.graph"])
    assert [(p.slug, mods) for p, mods in pages] == [
        ("laws", ["laws", "laws.ogden"]),
        ("analysis", ["analysis.equilibria", "analysis.graph"]),
    ]
    text = hook.markdown(*pages[1])
    assert "::: ogdenfit.analysis.equilibria" in text.splitlines()


def test_the_api_index_lists_exactly_the_public_names():
    text = API_INDEX.read_text(encoding="utf-8")
    listed = {m["name"] for m in PUBLIC_LINK.finditer(text)}
    if "`of.__version__`" in text:
        listed.add("__version__")
    assert listed == set(ogdenfit.__all__)


def test_the_api_index_links_each_name_to_where_it_is_defined():
    text = API_INDEX.read_text(encoding="utf-8")
    for match in PUBLIC_LINK.finditer(text):
        obj = getattr(ogdenfit, match["name"])
        if isinstance(obj, type(ogdenfit)):
            where = obj.__name__
        else:
            where = f"{obj.__module__}.{obj.__qualname__}"
        assert match["target"] == where, match[0]


#: a dotted name in code, ``ogdenfit.fitting.problem.Problem``, in the README or a docs page
DOTTED = re.compile(r"`(?P<name>ogdenfit(?:\.\w+)+)")


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False
        return True
    return False


def _dotted_names() -> list[tuple[str, str]]:
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    found = set()
    for page in pages:
        for match in DOTTED.finditer(page.read_text(encoding="utf-8")):
            found.add((str(page.relative_to(ROOT)), match["name"]))
    return sorted(found)


@pytest.mark.parametrize(("page", "name"), _dotted_names())
def test_dotted_names_in_the_docs_exist(page, name):
    """A module, class or function the docs name by its path is there (nothing went stale)."""
    assert _resolves(name), f"{page} names {name}, which does not exist"
