"""Griffe extension: load the folders of ``ogdenfit`` that have no ``__init__.py``.

Python imports ``ogdenfit.fitting.least_squares`` although ``src/ogdenfit/fitting/`` has no
``__init__.py`` (a PEP 420 namespace portion inside a regular package), but griffe, which
reads the source for the API pages, skips such folders on purpose. This extension, run once
the package is loaded, adds each such folder as a namespace module and loads the modules and
regular packages in it, so that ``::: ogdenfit.fitting.least_squares`` finds its object.

It does nothing for a folder that has an ``__init__.py``: once every subpackage has one, the
extension can be dropped from ``mkdocs.yml``.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import griffe

logger = logging.getLogger(__name__)


class NamespaceSubpackages(griffe.Extension):
    """Add the ``__init__``-less folders of a loaded package as namespace modules."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        if isinstance(pkg.filepath, Path) and pkg.filepath.name == "__init__.py":
            self._add_folders(pkg, pkg.filepath.parent, loader)

    def _add_folders(
        self, module: griffe.Module, folder: Path, loader: griffe.GriffeLoader
    ) -> None:
        for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
            if sub.name.startswith((".", "_")) or not any(sub.rglob("*.py")):
                continue
            if (sub / "__init__.py").exists():
                child = module.members.get(sub.name)
                if isinstance(child, griffe.Module):
                    self._add_folders(child, sub, loader)
                continue
            if sub.name in module.members:
                continue
            namespace = griffe.Module(
                sub.name,
                filepath=[sub],
                lines_collection=loader.lines_collection,
                modules_collection=loader.modules_collection,
            )
            module.set_member(sub.name, namespace)
            for path in sorted(sub.glob("*.py")):
                self._load(namespace, path.stem, path, loader, submodules=False)
            for package in sorted(p for p in sub.iterdir() if (p / "__init__.py").exists()):
                self._load(namespace, package.name, package / "__init__.py", loader)
            self._add_folders(namespace, sub, loader)

    @staticmethod
    def _load(
        parent: griffe.Module,
        name: str,
        path: Path,
        loader: griffe.GriffeLoader,
        *,
        submodules: bool = True,
    ) -> None:
        # griffe has no public call for "load this file as a submodule of that module"; this
        # is what its loader does for the submodules it finds itself
        try:
            child = loader._load_module(name, path, submodules=submodules, parent=parent)
        except griffe.LoadingError as error:
            logger.warning("could not load %s: %s", path, error)
            return
        parent.set_member(name, child)
