"""What every command shares: the consoles, `fail`, `guarded` and the Typer that wraps each command in it.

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
    `~impedance_synth.core.errors.ImpedanceSynthError` family.
3
    An unexpected exception: a bug in impedance_synth.  Its traceback is
    printed on stderr, then ``error: this is a bug in impedance_synth (please
    report it): <type>: <message>``.

Files are written only when a design exists, atomically.  Text that comes from
specs, results or messages is printed literally, never read as rich markup.
"""

from __future__ import annotations

import functools
import sys
import traceback
from collections.abc import Callable
from typing import Any, NoReturn, TypeVar

import typer
import typer.exceptions
from rich.console import Console
from rich.markup import escape

from impedance_synth.core.errors import (
    ImpedanceSynthError,
    InfeasibleError,
    SimulationError,
    SolverFailedError,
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


def warn(message: str) -> None:
    """Print ``warning: message`` on stderr (literally: brackets in it are not rich markup)."""
    err.print(f"[bold yellow]warning:[/] {escape(message)}", highlight=False, markup=True)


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
