"""What every method's result shares, and the shape of a method module.

A method module (one per ``method:`` of a spec, listed in `impedance_synth.methods.registry`)
provides the `Method` functions.  Its result derives from `Result`: a name, the method, its poses
under one field name (``poses``, each with the joint pose ``q``), its claims, ``passed`` computed
from them, the JSON document (``to_dict``), ``write``, ``verify`` and ``plot``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

from impedance_synth.core.claims import Claim, Report, _all_hold
from impedance_synth.core.errors import SpecError

__all__ = ["Method", "Result", "check_options"]


def check_options(method: str, options: dict, allowed, *, what: str = "solve_file") -> None:
    """`SpecError` naming the options of ``options`` that are not in ``allowed`` (never ignored)."""
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        takes = f"takes {', '.join(sorted(allowed))}" if allowed else "takes no option"
        raise SpecError(f"{what} of method {method!r}: unknown option(s) {', '.join(unknown)}; it {takes}")


@runtime_checkable
class Method(Protocol):
    """The functions of a method module.

    ``parse_spec(data, source)`` validates a mapping; ``load_spec(path)`` reads and validates a
    YAML file and answers ``(spec, folder)``; ``solve(spec, base_dir, **options)`` designs and
    verifies; ``solve_file(path, **options)`` does both (an option the method does not take is
    an error, never ignored); ``verify(doc, **options)`` re-checks a stored result and answers a
    `Report`; ``print_result(result, console)`` prints a table.
    """

    def parse_spec(self, data: Any, source: str = "spec") -> Any: ...

    def load_spec(self, path: str | Path) -> tuple[Any, Path]: ...

    def solve(self, spec: Any, base_dir: Path | None = None, **options) -> "Result": ...

    def solve_file(self, path: str | Path, **options) -> "Result": ...

    def verify(self, doc: dict, **options) -> Report: ...

    def print_result(self, result: "Result", console) -> None: ...


class Result:
    """Base of every method's result.

    Subclasses are dataclasses with at least ``name``, ``poses`` and the claims of their own
    verification, and define `claims`, `to_dict` and `plot`; they set `method`.
    """

    #: The ``method:`` of the spec this result solves.
    method: ClassVar[str] = ""

    @property
    def claims(self) -> list[Claim]:
        raise NotImplementedError

    @property
    def passed(self) -> bool:
        """Every required claim of the result's own verification holds."""
        return _all_hold(self.claims)

    @property
    def report(self) -> Report:
        """The result's own verification as a `Report`."""
        return Report(list(self.claims))

    def to_dict(self) -> dict:
        raise NotImplementedError

    def plot(self, *args, **kwargs):
        """A figure of the design (the method's plotting module); answers its axes."""
        raise NotImplementedError

    def write(self, path: str | Path) -> Path:
        """Write the JSON document atomically to ``path`` (a folder: ``path/<name>.json``)."""
        from impedance_synth.core.jsonio import write_json

        path = Path(path)
        if path.suffix != ".json":
            path = path / f"{self.name}.json"
        return write_json(path, self.to_dict())

    def verify(self, **options) -> Report:
        """Re-check the stored document from scratch, as ``impedance-synth verify`` does."""
        from impedance_synth.methods.registry import method_module

        return method_module(self.method).verify(self.to_dict(), **options)

    def print(self, console=None) -> None:
        """The method's table of this result (on ``console``, default a new rich console)."""
        from rich.console import Console

        from impedance_synth.methods.registry import method_module

        method_module(self.method).print_result(self, console or Console())
