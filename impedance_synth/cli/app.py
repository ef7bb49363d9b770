"""The ``impedance-synth`` application: every command group registered on one guarded Typer.

Exit codes and the error rules are those of `impedance_synth.cli.common.guarded`.
"""

from __future__ import annotations

import importlib

from impedance_synth.cli.common import _Typer

__all__ = ["app", "main"]

app = _Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,  # `guarded` reports every exception itself
    help="Stiffness and damping for robot impedance controllers, with certificates (passivity, local L2 gain).",
)

# One module per command group, each defining ``register(app)``.  Listed explicitly: no plugin
# discovery, no star imports.  The design commands come first (the order of ``--help``).
_COMMAND_MODULES: tuple[str, ...] = ("impedance_synth.cli.design", "impedance_synth.cli.workflows",
                                     "impedance_synth.cli.sim", "impedance_synth.cli.robot",
                                     "impedance_synth.cli.compare")
_COMMAND_MODULES += ("impedance_synth.cli.export",)

for _name in _COMMAND_MODULES:
    importlib.import_module(_name).register(app)


def main() -> None:  # pragma: no cover - console entry
    app()
