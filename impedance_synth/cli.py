"""The ``impedance-synth`` command line: a thin layer over the method modules.

Every command runs its whole body through `guarded`, which turns the package's
errors into one line on stderr and an exit code:

0
    Success: a design exists and every claim of its verification holds.
1
    No design (infeasible LMI, solver failure), a failed simulation, a claim or
    check that does not hold, or a file that cannot be written.
2
    A wrong spec, result or option (the message names the field), a singular
    pose, or wrong command-line usage: any other error of the
    `~impedance_synth.exceptions.ImpedanceSynthError` family.
3
    An unexpected exception: a bug in impedance_synth.  Its traceback is
    printed on stderr, then ``error: this is a bug in impedance_synth (please
    report it): <type>: <message>``.

Files are written only when a design exists, atomically.  Text that comes from
specs, results or messages is printed literally, never read as rich markup.
"""

from __future__ import annotations

import functools
import importlib.resources
import sys
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn, Optional, TypeVar

import typer
import typer.exceptions
from rich.console import Console
from rich.markup import escape

from .exceptions import (
    ImpedanceSynthError,
    InfeasibleError,
    SimulationError,
    SolverFailedError,
    SpecError,
)

console = Console()
err = Console(stderr=True, soft_wrap=True)  # messages are not wrapped: they can be grepped

T = TypeVar("T")

#: Exit code of an unexpected exception (a bug).
EXIT_BUG = 3


def fail(message: str, code: int) -> NoReturn:
    """Print ``error: message`` on stderr and exit with ``code``.

    Parameters
    ----------
    message : str
        Printed literally (brackets in it are not rich markup).
    code : int
        Exit code.
    """
    err.print(f"[bold red]error:[/] {escape(message)}", highlight=False, markup=True)
    raise typer.Exit(code)


def _type_name(e: BaseException) -> str:
    cls = type(e)
    return cls.__qualname__ if cls.__module__ == "builtins" else f"{cls.__module__}.{cls.__qualname__}"


def guarded(call: Callable[[], T]) -> T:
    """Run ``call`` and map every exception to a message on stderr and an exit code.

    Parameters
    ----------
    call : callable
        Takes no argument.

    Returns
    -------
    object
        The value of ``call()``.

    Notes
    -----
    `InfeasibleError`, `SolverFailedError` and `SimulationError` exit 1; every
    other `ImpedanceSynthError` exits 2; an `OSError` (a file that cannot be
    written) exits 1.  Any other exception is a bug: its traceback goes to
    stderr, then one ``error: this is a bug in impedance_synth …`` line, and the
    exit code is 3.  ``typer.Exit``, ``typer.Abort``, usage errors
    (``typer.BadParameter``), ``KeyboardInterrupt`` and ``SystemExit`` pass
    through untouched.
    """
    try:
        return call()
    except (typer.Exit, typer.Abort, typer.exceptions.TyperException):  # exits and usage errors
        raise
    except InfeasibleError as e:
        fail(f"status infeasible: {e}", 1)
    except SolverFailedError as e:
        fail(f"solver failed: {e}", 1)
    except SimulationError as e:
        fail(f"simulation failed: {e}", 1)
    except ImpedanceSynthError as e:  # a wrong spec, result, option or pose: the message names it
        fail(str(e), 2)
    except OSError as e:
        fail(f"cannot write: {e}", 1)
    except Exception as e:
        traceback.print_exception(type(e), e, e.__traceback__, file=sys.stderr)
        message = f"{_type_name(e)}: {e}" if str(e) else _type_name(e)
        fail(f"this is a bug in impedance_synth (please report it): {message}", EXIT_BUG)


def _guarded_command(f: Callable[..., Any]) -> Callable[..., Any]:
    """``f`` with its whole body, printing included, run inside `guarded`."""

    @functools.wraps(f)  # typer reads the parameters and help of ``f`` through __wrapped__
    def command(*args, **kwargs):
        return guarded(lambda: f(*args, **kwargs))

    return command


class _Typer(typer.Typer):
    """A `typer.Typer` whose commands, wherever they are registered, run inside `guarded`."""

    def command(self, *args, **kwargs):
        register = super().command(*args, **kwargs)

        def decorator(f):
            register(_guarded_command(f))
            return f

        return decorator


app = _Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,  # `guarded` reports every exception itself
    help="Stiffness and damping for robot impedance controllers, with certificates (passivity, local L2 gain).",
)

DEMO_PROBLEM = "larby_two_link_gamma10.yaml"

#: Larby & Forni §V-A, the table after Fig. 4: the paper's own 2-link gains at γ = 10.
PAPER_TWO_LINK_GAMMA10 = ([35.38, 293.61], [31.2, 14.32])


def _solve(path: Path, options: dict):
    from .spec.methods import method_module, method_of_file

    module = method_module(method_of_file(path))
    return module, module.solve_file(path, **{k: v for k, v in options.items() if v is not None})


@app.command()
def solve(
    spec: Path = typer.Argument(..., help="YAML task spec"),
    out: Path = typer.Option(Path("results"), "-o", "--out", help="folder for <name>.json"),
    solver: Optional[str] = typer.Option(None, help="LMI solver: CVXOPT, CLARABEL, SCS or MOSEK (overrides the spec)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the path of the result"),
) -> None:
    """Solve a task spec (any method) and write DIR/<name>.json."""
    from .results import write_json

    module, result = _solve(spec, {"solver": solver})
    path = write_json(out / f"{result.name}.json", result.to_dict())
    if not quiet:
        module.print_result(result, console)
    console.print(f"wrote {escape(str(path))}")
    if not result.passed:
        fail("the independent verification of the design failed (see the claims in the result)", 1)


@app.command()
def verify(
    result: Path = typer.Argument(..., help="result JSON (or YAML with spec, gains and gamma)"),
    gamma: Optional[float] = typer.Option(None, help="check the L2 gain against this γ instead of the file's"),
) -> None:
    """Re-check a result, or hand-written gains, against plants rebuilt from its spec."""
    from .report import print_claims
    from .results import read_json
    from .spec.methods import method_module

    doc = read_json(result)
    module = method_module(doc.get("method", "hinf"))
    if not hasattr(module, "verify"):
        raise SpecError(f"method {doc.get('method')!r} has no verify; its checks run in solve")
    report = module.verify(doc, **({} if gamma is None else {"gamma": gamma}))
    print_claims(report, console, title=f"verification of {escape(result.name)}")
    if not report.passed:
        fail("a claim does not hold", 1)
    console.print("[green]every claim holds[/]")


@app.command()
def demo(solver: Optional[str] = typer.Option(None, help="LMI solver (default: the package default)")) -> None:
    """Solve the embedded default problem (Larby & Forni §V-A, 2-link arm, γ = 10) and print it."""
    ref = importlib.resources.files("impedance_synth") / "problems" / DEMO_PROBLEM
    with importlib.resources.as_file(ref) as path:
        module, result = _solve(path, {"solver": solver})
    module.print_result(result, console)
    k, b = PAPER_TWO_LINK_GAMMA10
    console.print(f"paper (Larby & Forni §V-A, γ = 10): k = {k} N/m, b = {b} N·s/m — one feasible point among many")
    if not result.passed:
        fail("the independent verification of the design failed", 1)


@app.command()
def problems() -> None:
    """List the problems shipped with the package (the papers' examples)."""
    import yaml
    from rich.table import Table

    t = Table(title="problems (impedance_synth/problems; ./problems in a clone)")
    t.add_column("file")
    t.add_column("method")
    t.add_column("description")
    root = importlib.resources.files("impedance_synth") / "problems"
    for f in sorted(root.iterdir(), key=lambda p: p.name):
        if f.name.endswith(".yaml"):
            doc = yaml.safe_load(f.read_text())
            t.add_row(escape(f.name), escape(str(doc.get("method", "hinf"))), escape(str(doc.get("description", ""))))
    console.print(t)


# Commands of other layers (simulation, sweeps) register themselves here; each module
# defines ``register(app)``.  Listed explicitly: no plugin discovery, no star imports.
_COMMAND_MODULES: tuple[str, ...] = ("impedance_synth.sweep_commands", "impedance_synth.sim.commands")

for _name in _COMMAND_MODULES:
    importlib.import_module(_name).register(app)


def main() -> None:  # pragma: no cover - console entry
    app()
