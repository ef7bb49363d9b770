"""Sphinx directive ``api-modules``: the API reference of one layer, every public module of it.

``.. api-modules:: impedance_synth.core`` emits one ``automodule`` for the package and for every
module below it whose name has no leading underscore, in alphabetical order, with the members of
its ``__all__`` that it defines itself (`home_members`).  Objects are documented in the module that defines
them: a name a package re-exports is listed there and documented once, at its home.  A new
module appears without editing a page.  ``:exclude: MODULE, ...`` leaves modules out (their
whole subtree) and ``:exclude-members: NAME, ...`` passes names on to autodoc.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

from docutils import nodes
from docutils.parsers.rst import Directive, directives
from docutils.statemachine import StringList
from sphinx.util.nodes import nested_parse_with_titles


def home_members(module_name: str) -> list[str]:
    """The public names of ``module_name`` that it defines itself, in ``__all__`` order.

    A class or function counts where its ``__module__`` says; a constant counts where the source
    documents it with a ``#:`` comment (re-exports of a package are documented at their home).
    """
    from sphinx.pycode import ModuleAnalyzer

    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n in vars(module) if not n.startswith("_")]
    try:
        attr_docs = {name for scope, name in ModuleAnalyzer.for_module(module_name).find_attr_docs() if not scope}
    except Exception:
        attr_docs = set()
    out = []
    for name in names:
        obj = getattr(module, name, None)
        home = getattr(obj, "__module__", None)
        if inspect.ismodule(obj):
            continue
        if (inspect.isclass(obj) or inspect.isroutine(obj)) and home is not None:
            if home == module_name:
                out.append(name)
        elif name in attr_docs:
            out.append(name)
    return out


def public_modules(package: str, exclude: tuple[str, ...] = ()) -> list[str]:
    """``package`` and its public submodules, minus ``exclude`` and everything below them."""
    pkg = importlib.import_module(package)
    names = [package]
    if hasattr(pkg, "__path__"):
        for info in pkgutil.walk_packages(pkg.__path__, prefix=package + "."):
            if any(part.startswith("_") for part in info.name.split(".")):
                continue
            names.append(info.name)
    return sorted(n for n in names if not any(n == e or n.startswith(e + ".") for e in exclude))


class ApiModules(Directive):
    """``.. api-modules:: PACKAGE`` (see the module docstring)."""

    required_arguments = 1
    option_spec = {"exclude": directives.unchanged, "exclude-members": directives.unchanged}

    def run(self) -> list[nodes.Node]:
        exclude = tuple(s.strip() for s in self.options.get("exclude", "").split(",") if s.strip())
        lines: list[str] = []
        for name in public_modules(self.arguments[0], exclude):
            members = home_members(name)
            lines += [name, "-" * len(name), "", f".. automodule:: {name}"]
            lines.append(f"   :members: {', '.join(members)}" if members else "   :no-members:")
            if "exclude-members" in self.options:
                lines.append(f"   :exclude-members: {self.options['exclude-members']}")
            lines.append("")
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source=f"<api-modules {self.arguments[0]}>"),
                                 container, self.content_offset)
        return container.children


def setup(app):
    app.add_directive("api-modules", ApiModules)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
