"""JSON-ready values and result files written atomically.

`plain` turns numpy values into JSON-ready Python (non-finite floats become None);
`write_json` writes through a temporary file renamed into place, so a failed run never
leaves a partial file; `read_json` reads a result (JSON, or YAML for hand-written gains).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from impedance_synth.core.errors import SpecError

__all__ = ["plain", "write_json", "read_json"]


def plain(x: Any) -> Any:
    """numpy → JSON-ready Python (lists, floats; inf/nan as strings are avoided: None)."""
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return f if math.isfinite(f) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json(path: str | Path, doc: dict) -> Path:
    """Write ``doc`` to ``path`` atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(plain(doc), f, indent=2)
            f.write("\n")
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; results are ordinary files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_json(path: str | Path) -> dict:
    """Read a result (JSON, or YAML for hand-written gains) as a dict."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SpecError(f"cannot read result {str(path)!r}: {e.strerror}") from None
    if path.suffix in (".yaml", ".yml"):
        import yaml

        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise SpecError(f"{path.name}: not valid YAML: {e}") from None
    else:
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise SpecError(f"{path.name}: not valid JSON: {e}") from None
    if not isinstance(doc, dict):
        raise SpecError(f"{path.name}: expected a JSON object with fields spec, gains, gamma")
    return doc
