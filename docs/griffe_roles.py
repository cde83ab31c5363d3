"""Griffe extension of the API reference (loaded by mkdocs.yml): the docstrings' reST idioms in Markdown.

The docstrings are Google style with Sphinx cross-reference roles (``:class:`~auv_gym.Simulator```),
which Markdown would print literally. This extension, run on every object griffe loads:

- turns each role into an optional autorefs link: a link where the target is documented, plain code
  where it is not (private helpers), resolving relative names (``AUVVectorEnv``, ``.tuning``) in the
  object's scope; ``~`` keeps the last component as the title, as in Sphinx;
- turns a reST literal-block marker (a line ending in ``::``) into ``:`` (the indented block that
  follows is already a Markdown code block);
- gives classes whose docstring is written at import time (the env classes: their Gymnasium-style
  docstrings are generated from the observation table) their runtime docstring.
"""

from __future__ import annotations

import importlib
import inspect
import re
import sys
from pathlib import Path

from griffe import Docstring, Extension, NameResolutionError, Object

_ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|obj|exc):`(~?)([\w.]+)`")
_LITERAL_MARKER = re.compile(r"(?<=\S)::[ \t]*$", flags=re.MULTILINE)
_SOURCES = Path(__file__).resolve().parent.parent  # the repository: mkdocs.yml documents its packages


def _target(obj: Object, name: str, collection) -> str:
    """The full (canonical where known) path that ``name`` names in ``obj``'s scope."""
    if name.startswith("."):
        module = obj.module
        package = module.path if module.is_init_module else module.parent.path
        dots = len(name) - len(name.lstrip("."))
        package = package.rsplit(".", dots - 1)[0] if dots > 1 else package
        path = f"{package}.{name.lstrip('.')}"
    else:
        head, _, tail = name.partition(".")
        try:
            path = obj.resolve(head) + (f".{tail}" if tail else "")
        except NameResolutionError:
            path = name
    try:
        return collection[path].canonical_path
    except Exception:  # not loaded, or an alias griffe cannot follow: the written path is the best guess
        return path


class SphinxRoles(Extension):
    """Rewrite each object's docstring once the package is loaded (see the module docstring)."""

    def on_object(self, *, obj: Object, loader, **kwargs) -> None:
        if obj.is_class and obj.docstring is None:
            self._runtime_docstring(obj, loader)
        if obj.docstring is None:
            return
        collection = loader.modules_collection

        def link(match: re.Match) -> str:
            short, name = match.groups()
            title = name.rsplit(".", 1)[-1] if short else name.lstrip(".")
            return f'<autoref identifier="{_target(obj, name, collection)}" optional><code>{title}</code></autoref>'

        obj.docstring.value = _LITERAL_MARKER.sub(":", _ROLE.sub(link, obj.docstring.value))

    @staticmethod
    def _runtime_docstring(obj: Object, loader) -> None:
        if str(_SOURCES) not in sys.path:  # import the tree being documented, not an installed copy
            sys.path.insert(0, str(_SOURCES))
        try:
            runtime = getattr(importlib.import_module(obj.module.path), obj.name)
        except Exception:  # not importable here: leave the object undocumented, as static analysis found it
            return
        doc = vars(runtime).get("__doc__") if isinstance(runtime, type) else None
        if doc:
            obj.docstring = Docstring(
                inspect.cleandoc(doc),
                parent=obj,
                parser=loader.docstring_parser,
                parser_options=loader.docstring_options,
            )
