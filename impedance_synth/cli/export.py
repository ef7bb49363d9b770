"""The ``export`` command: a certified design's gains in a controller's parameter file or a neutral YAML."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from impedance_synth.cli.common import console, fail, warn
from impedance_synth.core.report import literal


def export(
    result: Path = typer.Argument(..., help="result JSON of impedance-synth solve (method hinf, damping or modal)"),
    format: str = typer.Option(..., "--format", "-f", help="neutral, cartesian_compliance_controller or "
                                                          "franka_cartesian_impedance"),
    out: Optional[Path] = typer.Option(None, "-o", "--out", help="file to write (default <result>.<format>.yaml "
                                                                  "beside the result)"),
    compliance_link: Optional[str] = typer.Option(None, help="cartesian_compliance_controller: the "
                                                             "compliance_ref_link (default the design's frame)"),
    base_link: Optional[str] = typer.Option(None, help="cartesian_compliance_controller: the robot_base_link "
                                                       "(default the first link fixed to the world)"),
) -> None:
    """Verify a result, then write its gains in FORMAT; refuse a design the controller cannot hold."""
    from impedance_synth.workflows.export import UncertifiedError, export_file

    try:
        path, exported = export_file(result, format, out, compliance_link=compliance_link, base_link=base_link)
    except UncertifiedError as e:
        fail(str(e), 1)
    for w in exported.warnings:
        warn(w)
    literal(console, f"wrote {path}")


def register(app: typer.Typer) -> None:
    """Add ``export`` to ``app``."""
    app.command()(export)
