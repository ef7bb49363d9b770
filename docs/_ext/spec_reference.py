"""Sphinx directive ``spec-reference``: the YAML spec of a method, rendered from its pydantic models.

``.. spec-reference:: hinf`` finds the model that the method module's ``parse_spec`` returns
(`impedance_synth.methods.registry.METHODS` lists the modules) and renders it and every model
reachable from its fields: one table per model with each field's name, type, default and
meaning.  ``.. spec-reference:: impedance_synth.workflows.scenario_spec.SimulationSpec`` renders
a model named by its import path.  The meaning is the field's ``Field(description=...)``, else
its ``#:`` comment in the source, else the model's docstring says it.  Nothing here is written by
hand, so the page cannot drift from the schema.
"""

from __future__ import annotations

import enum
import importlib
import inspect
import types
import typing
from typing import Any, Literal, Union, get_args, get_origin

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from pydantic import BaseModel
from pydantic_core import PydanticUndefined
from sphinx.pycode import ModuleAnalyzer
from sphinx.util.nodes import nested_parse_with_titles

from docstrings import escape_bars

_SIMPLE = {float: "number", int: "integer", str: "string", bool: "true | false", type(None): "null",
           Any: "any"}


def method_model(target: str) -> type[BaseModel]:
    """The pydantic model of ``target``: a method name of the registry or ``module.Class``."""
    from impedance_synth.methods.registry import METHODS

    if target in METHODS:
        module = importlib.import_module(METHODS[target])
        parse = module.parse_spec
        hints = typing.get_type_hints(parse, vars(inspect.getmodule(parse)))
        return hints["return"]
    module_name, _, name = target.rpartition(".")
    return getattr(importlib.import_module(module_name), name)


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out: list[type[BaseModel]] = []
    for arg in get_args(annotation):
        out.extend(_models_in(arg))
    return out


def reachable_models(root: type[BaseModel]) -> list[type[BaseModel]]:
    """``root`` and every model its fields mention, in the order first met (depth first)."""
    seen: list[type[BaseModel]] = []

    def visit(model: type[BaseModel]) -> None:
        if model in seen:
            return
        seen.append(model)
        for field in model.model_fields.values():
            for sub in _models_in(field.annotation):
                visit(sub)

    visit(root)
    return seen


def _anchor(prefix: str, model: type[BaseModel]) -> str:
    return f"spec-{prefix}-{model.__name__}".lower().replace("_", "-")


def type_text(annotation: Any, prefix: str) -> str:
    """A reader's name of a type annotation, in rST (models become links)."""
    if annotation in _SIMPLE:
        return _SIMPLE[annotation]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return f":ref:`{annotation.__name__} <{_anchor(prefix, annotation)}>`"
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        return " | ".join(f"``{m.value}``" for m in annotation)
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is typing.Annotated:
        return type_text(args[0], prefix)
    if origin is Literal:
        return " | ".join(f"``{a}``" for a in args)
    if origin in (Union, types.UnionType):
        parts = [type_text(a, prefix) for a in args]
        # Num = float | str: a number or an expression such as pi/2
        if set(args) >= {float, str}:
            parts = [p for p in parts if p not in ("number", "string")]
            parts.insert(0, "number or expression")
        return " | ".join(dict.fromkeys(parts))
    if origin is list:
        inner = type_text(args[0], prefix) if args else "any"
        return f"list of ({inner})" if " | " in inner else f"list of {inner}"
    if origin is dict:
        key, value = (type_text(a, prefix) for a in args) if args else ("any", "any")
        return f"mapping {key} → {value}"
    return f"``{getattr(annotation, '__name__', annotation)}``"


def _annotated_bounds(annotation: Any, each: bool = False) -> list[tuple[Any, bool]]:
    """The constraint objects of the ``Annotated`` types inside ``annotation`` (through unions and
    lists: a bounded type of `impedance_synth.core.ranges` in ``X | None`` or ``list[X]``), each
    with whether it applies to every entry of a list."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is typing.Annotated:
        out = []
        for meta in args[1:]:
            for m in (getattr(meta, "metadata", None) or [meta]):
                out.append((m, each))
        return out + _annotated_bounds(args[0], each)
    if origin in (Union, types.UnionType):
        return [c for a in args for c in _annotated_bounds(a, each)]
    if origin is list and args:
        return _annotated_bounds(args[0], True)
    return []


def _constraints(field) -> str:
    words = {"gt": ">", "ge": "≥", "lt": "<", "le": "≤"}
    out = []
    for meta, each in [(m, False) for m in field.metadata] + _annotated_bounds(field.annotation):
        for attr, sign in words.items():
            value = getattr(meta, attr, None)
            if value is not None:
                text = f"{sign} {value:g}"
                text = f"each {text}" if each else text
                if text not in out:
                    out.append(text)
        if getattr(meta, "min_length", None) is not None:
            out.append(f"at least {meta.min_length} entries")
        if getattr(meta, "max_length", None) is not None:
            out.append(f"at most {meta.max_length} entries")
        if getattr(meta, "pattern", None):
            out.append(f"matches ``{meta.pattern}``")
    return "; ".join(out)


def default_text(field) -> str:
    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        value = field.default_factory()
        if isinstance(value, BaseModel):
            return "its fields' defaults"
        return f"``{value!r}``" if value != [] else "``[]``"
    value = field.default
    if value is None or value is PydanticUndefined:
        return "—"
    if isinstance(value, str):
        return f'``"{value}"``'
    return f"``{value}``"


def _attribute_docs(model: type[BaseModel]) -> dict[str, str]:
    """The ``#:`` comments of the fields of ``model`` and its bases."""
    docs: dict[str, str] = {}
    for klass in reversed(model.__mro__):
        if not (isinstance(klass, type) and issubclass(klass, BaseModel)) or klass is BaseModel:
            continue
        try:
            found = ModuleAnalyzer.for_module(klass.__module__).find_attr_docs()
        except Exception:  # a model defined outside a readable source file has no comments
            continue
        for (scope, name), lines in found.items():
            if scope == klass.__qualname__:
                docs[name] = " ".join(line.strip() for line in lines if line.strip())
    return docs


def _escaped(text: str) -> str:
    """``text`` with ``|x|`` kept as written (see `docstrings.escape_bars`)."""
    lines = text.splitlines()
    escape_bars(None, None, None, None, None, lines)
    return "\n".join(lines)


def _cell(text: str) -> list[str]:
    lines = [line for line in (text or "").splitlines()] or [""]
    return [lines[0]] + [f"    {line}" if line.strip() else "" for line in lines[1:]]


def model_rst(model: type[BaseModel], prefix: str) -> list[str]:
    """The rST of one model: a labelled rubric, its docstring and a table of its fields."""
    comments = _attribute_docs(model)
    doc = inspect.cleandoc(model.__doc__ or "")
    lines = [f".. _{_anchor(prefix, model)}:", "", f".. rubric:: {model.__name__}", ""]
    if doc:
        lines += _escaped(doc).splitlines() + [""]
    lines += [".. list-table::", "   :header-rows: 1", "   :widths: 16 30 14 40", "",
              "   * - field", "     - type", "     - default", "     - meaning"]
    for name, field in model.model_fields.items():
        meaning = field.description or comments.get(name, "")
        meaning = _escaped(meaning)
        extra = _constraints(field)
        if extra:
            meaning = f"{meaning} ({extra})" if meaning else extra.capitalize()
        for i, cell in enumerate((f"``{field.alias or name}``", type_text(field.annotation, prefix),
                                  default_text(field), meaning)):
            first, *rest = _cell(cell)
            lines.append(f"   {'* -' if i == 0 else '  -'} {first}")
            lines += [f"       {line}" if line else "" for line in rest]
    lines.append("")
    return lines


class SpecReference(Directive):
    """``.. spec-reference:: METHOD-or-module.Model`` (see the module docstring)."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        target = self.arguments[0]
        root = method_model(target)
        prefix = target.rpartition(".")[2].lower()
        lines: list[str] = []
        for model in reachable_models(root):
            lines += model_rst(model, prefix)
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source=f"<spec-reference {target}>"), container,
                                 self.content_offset)
        return container.children


def setup(app):
    app.add_directive("spec-reference", SpecReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
