"""One point of a sweep, solved and verified on a worker; `solve_spec` also serves certify's re-synthesis."""

from __future__ import annotations

import os
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import yaml

from impedance_synth.core.errors import InfeasibleError, SingularPoseError, SolverFailedError, SpecError

__all__ = ["POINT_STATUSES", "solve_spec", "solve_point"]

#: Status of a finished point; all but "solved" are failures with a ``reason``.
POINT_STATUSES = ("solved", "infeasible", "singular_pose", "solver_error", "spec_error", "error")


def solve_spec(module, spec: dict, base_dir: str | None):
    """Solve a spec dict through a method module (used by the sweep and by certify's re-synthesis).

    ``module.solve(spec, base_dir)`` when the module has it (the H∞ method does);
    otherwise the spec is written to a scratch YAML file with a unique name beside the
    original spec (so that relative paths in it still resolve), given to
    ``module.solve_file`` and removed (an input, not a result: no atomic write needed).

    Parameters
    ----------
    module : module
        A method module (`impedance_synth.methods.registry.method_module`).
    spec : dict
        The spec, as the method's schema reads it.
    base_dir : str or None
        Folder that relative paths of the spec are relative to.

    Returns
    -------
    impedance_synth.methods.base.Result
    """
    base = Path(base_dir) if base_dir else None
    if callable(getattr(module, "solve", None)):
        return module.solve(spec, base)
    folder = base if base is not None and os.access(base, os.W_OK) else None
    fd, tmp = tempfile.mkstemp(prefix=".sweep-point-", suffix=".yaml", dir=folder)
    try:
        with os.fdopen(fd, "w") as f:
            yaml.safe_dump(spec, f, sort_keys=False)
        return module.solve_file(tmp)
    finally:
        Path(tmp).unlink(missing_ok=True)


def _failed_claims(doc: dict) -> str:
    ver = doc.get("verification") or {}
    bad = [c.get("name", "?") for c in ver.get("claims", []) if c.get("required", True) and not c.get("holds")]
    return "verification failed: " + ("; ".join(bad) if bad else "no claims reported")


def solve_point(method: str, spec: dict, base_dir: str | None = None) -> dict:
    """Design and verify one point; never raises for a failure of the design itself.

    Returns
    -------
    dict
        ``status`` (one of `POINT_STATUSES`), ``reason`` (empty when solved and
        verified), ``passed`` (the method's independent verification; None when not
        solved), ``doc`` (the result document, or None), ``warnings`` and ``time_s``.
    """
    from impedance_synth.methods.registry import method_module

    t0 = time.perf_counter()
    out: dict[str, Any] = {"status": "error", "reason": "", "passed": None, "doc": None, "warnings": []}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            module = method_module(method)
            result = solve_spec(module, spec, base_dir)
            doc = result.to_dict()
            passed = bool(result.passed)
            out.update(status="solved", passed=passed, doc=doc, reason="" if passed else _failed_claims(doc))
        except InfeasibleError as e:
            out.update(status="infeasible", reason=str(e))
        except SingularPoseError as e:
            out.update(status="singular_pose", reason=str(e))
        except SolverFailedError as e:
            out.update(status="solver_error", reason=str(e))
        except SpecError as e:
            out.update(status="spec_error", reason=str(e))
        except Exception as e:  # any other failure of this point is recorded, not raised
            out.update(status="error", reason=f"{type(e).__name__}: {e}")
    out["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    out["time_s"] = time.perf_counter() - t0
    return out
