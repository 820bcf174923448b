"""Griffe extension: Sphinx cross-reference roles in docstrings become links or code.

The docstrings are numpydoc, written for Sphinx: ``:func:`fit```, ``:class:`~ogdenfit.model.
FittedModel```, ``:meth:`pressure```. mkdocstrings does not read these roles, so they would
show as literal text. This extension rewrites each role, before the docstring is parsed, into
an optional mkdocs-autorefs cross-reference: a link when the target is rendered in the API
pages, its name in code otherwise (an attribute without a docstring, an external object such as
``numpy.ndarray``).

A role whose target looks like ours (relative, or under ``ogdenfit``) but names nothing in the
package is a broken reference, for example to a function that moved: it is logged as a
warning, which fails ``mkdocs build --strict``.

A paragraph ending in the reST literal-block marker ``::`` ends in ``:`` instead (the indented
block after it is a Markdown code block either way).
"""

from __future__ import annotations

import ast
import builtins
import functools
import html
import re
from typing import Any

import griffe

# griffe's logger: mkdocstrings routes it into mkdocs' log, so a warning here fails --strict
logger = griffe.logger

#: ``:role:`target``` and ``:role:`title <target>```; ``~`` shows the last component only
ROLE = re.compile(
    r":(?:py:)?(?P<role>func|meth|class|mod|attr|data|exc|obj|const)"
    r":`(?P<body>[^`]+)`"
)
EXPLICIT = re.compile(r"^(?P<title>.*?)\s*<(?P<target>[^<>]+)>$")
LITERAL_MARKER = re.compile(r"(?<=\S)::[ \t]*$", flags=re.MULTILINE)


def _objects(obj: griffe.Object):
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _objects(member)


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles in every docstring of a loaded package."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        self.lazy = _lazy_names(pkg)
        for obj in _objects(pkg):
            if obj.docstring is not None:
                text = ROLE.sub(
                    functools.partial(self._replace, obj=obj, pkg=pkg), obj.docstring.value
                )
                obj.docstring.value = LITERAL_MARKER.sub(":", text)

    def _replace(self, match: re.Match[str], obj: griffe.Object, pkg: griffe.Module) -> str:
        body = match["body"].strip()
        explicit = EXPLICIT.match(body)
        target = explicit["target"] if explicit else body
        short = target.startswith("~")
        target = target.lstrip("~!").rstrip("()")
        if explicit:
            title = explicit["title"]
        else:
            title = target.rpartition(".")[2] if short else target
        if match["role"] in {"func", "meth"} and not title.endswith(")"):
            title += "()"
        full = self._resolve(target, obj, pkg)
        code = f"<code>{html.escape(title)}</code>"
        if full is None:
            rendered = not any(part.startswith("_") for part in obj.path.split("."))
            if rendered and (target.split(".")[0] == pkg.name or "." not in target):
                line = (obj.docstring.lineno or 1) + obj.docstring.value.count(
                    "\n", 0, match.start()
                )
                where = f"{obj.relative_filepath}:{line}"
                logger.warning(
                    "%s: docstring of %s: %s names nothing in %s",
                    where,
                    obj.path,
                    match[0],
                    pkg.name,
                )
            return code
        return f'<autoref identifier="{html.escape(full)}" optional>{code}</autoref>'

    def _resolve(self, target: str, obj: griffe.Object, pkg: griffe.Module) -> str | None:
        """The full path ``target`` names from ``obj``'s scope, or None."""
        head, _, rest = target.partition(".")
        if head == pkg.name:
            full = target
            name, _, tail = rest.partition(".")
            if name in self.lazy:  # ogdenfit.fit: a name the package imports on first use
                module = self.lazy[name]
                full = module if module.rpartition(".")[2] == name else f"{module}.{name}"
                full = f"{full}.{tail}" if tail else full
        else:
            try:
                full = obj.resolve(head)
            except griffe.NameResolutionError:
                # a builtin (ValueError) or an external module (numpy.ndarray)
                return target if head not in {pkg.name} and "." in target else _builtin(target)
            full = f"{full}.{rest}" if rest else full
        if not full.startswith(pkg.name + ".") and full != pkg.name:
            return full  # external: an optional reference that renders as code
        try:
            member = pkg.modules_collection.get_member(full)
        except (KeyError, griffe.AliasResolutionError, ValueError):
            return None
        if member.is_alias:
            try:
                return member.final_target.path
            except griffe.AliasResolutionError:
                return member.target_path
        return member.path


def _builtin(target: str) -> str | None:
    return target if hasattr(builtins, target) else None


def _lazy_names(pkg: griffe.Module) -> dict[str, str]:
    """The package's ``_LAZY`` table (public name -> defining module), read from its source."""
    lazy = pkg.members.get("_LAZY")
    if lazy is None or getattr(lazy, "value", None) is None:
        return {}
    return ast.literal_eval(str(lazy.value))
