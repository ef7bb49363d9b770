"""Sphinx directive ``cli-reference``: every ``impedance-synth`` command, from the typer app itself.

``.. cli-reference::`` renders, per command of `impedance_synth.cli.app.app`, its usage line, its
help text and a table of its arguments and options (names, default, help).  typer ≥ 0.25 ships
its own copy of click, which sphinx-click does not recognise, so the command tree is read here.
"""

from __future__ import annotations

import inspect

import typer.main
from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from sphinx.util.nodes import nested_parse_with_titles


def _default(param) -> str:
    if param.required:
        return "**required**"
    value = param.default
    if value is None or callable(value):
        return "—"
    if getattr(param, "is_flag", False) and param.secondary_opts:
        return f"``{param.opts[-1] if value else param.secondary_opts[-1]}``"
    return f"``{value}``"


def cli_rst() -> list[str]:
    from impedance_synth.cli.app import app

    group = typer.main.get_command(app)
    root = group.context_class(group, info_name="impedance-synth")
    lines = []
    if group.help:
        lines += inspect.cleandoc(group.help).splitlines() + [""]
    for name, command in group.commands.items():
        if command.hidden:
            continue
        ctx = command.context_class(command, info_name=name, parent=root)
        title = f"impedance-synth {name}"
        lines += [f".. _cli-{name}:", "", title, "-" * len(title), ""]
        lines += ["::", "", "    " + command.get_usage(ctx).removeprefix("Usage: "), ""]
        lines += inspect.cleandoc(command.help or "").splitlines() + [""]
        params = [p for p in command.params if not getattr(p, "hidden", False)]
        if params:
            lines += [".. list-table::", "   :header-rows: 1", "   :widths: 28 17 55", "",
                      "   * - argument / option", "     - default", "     - meaning"]
            for p in params:
                names = ", ".join(f"``{o}``" for o in (p.opts + p.secondary_opts)) \
                    if p.param_type_name == "option" else f"``{p.name.upper()}``"
                lines += [f"   * - {names}", f"     - {_default(p)}", f"     - {p.help or ''}"]
            lines.append("")
    return lines


class CliReference(Directive):
    """``.. cli-reference::`` (see the module docstring)."""

    def run(self) -> list[nodes.Node]:
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(cli_rst(), source="<cli-reference>"), container,
                                 self.content_offset)
        return container.children


def setup(app):
    app.add_directive("cli-reference", CliReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
