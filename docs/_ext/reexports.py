"""Griffe extension: an object is documented once, in the module that defines it.

A module may re-export an object defined in another module of the package (``Problem`` is
defined in ``ogdenfit.fitting.problem`` and listed in ``ogdenfit.fitting.least_squares.__all__``
too). mkdocstrings renders every name a module exports, so the object would appear twice on
the API pages. This extension drops such re-exports from what each module exports *for the
documentation only*; the object is rendered where it is defined, and cross-references to the
re-exported name still resolve to it.
"""

from __future__ import annotations

from typing import Any

import griffe


def _modules(module: griffe.Module):
    yield module
    for member in module.members.values():
        if isinstance(member, griffe.Module) and not member.is_alias:
            yield from _modules(member)


class DocumentOnce(griffe.Extension):
    """Drop in-package re-exports from the modules' ``__all__`` as griffe records it."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        for module in _modules(pkg):
            if module is pkg or not module.exports:
                continue
            kept = []
            for name in module.exports:
                member = module.members.get(str(name))
                target = getattr(member, "target_path", "") if member is not None else ""
                if member is not None and member.is_alias and target.startswith(pkg.name + "."):
                    continue
                kept.append(name)
            module.exports = kept
