"""JSON-ready values and result files written atomically.

`plain` turns numpy values into JSON-ready Python (non-finite floats become None
unless asked to keep them); `atomic_write` writes any file through a temporary file
renamed into place, so a failed run never leaves a partial file; `write_json` writes
a result with it; `read_json` reads a result (JSON, or YAML for hand-written gains).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from impedance_synth.core.errors import SpecError

__all__ = ["plain", "atomic_write", "write_json", "read_json"]


def plain(x: Any, *, keep_nonfinite: bool = False) -> Any:
    """numpy values → JSON-ready Python, recursively.

    Arrays and tuples become lists, numpy scalars Python ``float``/``int``/``bool``,
    mapping keys ``str``.

    Parameters
    ----------
    x : any
        A value, or nested dicts, lists, tuples and arrays of values.
    keep_nonfinite : bool
        By default NaN and ±inf become None (``null``: strict JSON has no other
        spelling, and every result and record file of the package reads them so).
        True keeps them as floats, for callers that need the values themselves
        (``json.dump`` then writes ``NaN`` and ``Infinity``, which is not strict JSON).

    Returns
    -------
    any
        The same structure, built of dict, list, str, int, float, bool and None.
    """
    if isinstance(x, np.ndarray):
        return plain(x.tolist(), keep_nonfinite=keep_nonfinite)
    if isinstance(x, (list, tuple)):
        return [plain(v, keep_nonfinite=keep_nonfinite) for v in x]
    if isinstance(x, dict):
        return {k if isinstance(k, str) else str(k): plain(v, keep_nonfinite=keep_nonfinite) for k, v in x.items()}
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return f if keep_nonfinite or math.isfinite(f) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _umask() -> int:
    """The process's file-creation mask (read without changing it where /proc allows)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, content: str | bytes | Callable[[Path], Any]) -> Path:
    """Write a file atomically: into a temporary file beside it, then renamed into place.

    A reader sees the old file or the complete new one, never a partial one; on any
    failure the temporary file is removed and ``path`` is left as it was.  The file
    gets the permissions of an ordinary new file, ``0o666 & ~umask`` (a temporary file
    is created ``0o600``).  Missing parent folders are created.

    Parameters
    ----------
    path : str or Path
        The file to write.
    content : str, bytes or callable
        Text (written as UTF-8, line endings as given), bytes, or a function called
        with the temporary file's path that writes it (e.g. ``fig.savefig``; the
        temporary name ends with ``path``'s suffix, so formats are inferred alike).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    try:
        if callable(content):
            os.close(fd)
            content(Path(tmp))
        elif isinstance(content, (bytes, bytearray)):
            with os.fdopen(fd, "wb") as f:
                f.write(content)
        else:
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
                f.write(content)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json(path: str | Path, doc: dict) -> Path:
    """Write ``doc`` (through `plain`) to ``path`` as indented JSON, atomically (`atomic_write`)."""
    return atomic_write(path, json.dumps(plain(doc), indent=2) + "\n")


def load_yaml(text: str) -> Any:
    """``yaml.safe_load(text)``, by libyaml's parser where PyYAML was built with it (``CSafeLoader``).

    The same safe constructors, so the same documents; the C parser reads a spec of 10⁴ poses in
    0.32 s where the pure-Python one takes 2.15 s (measured).  Raises ``yaml.YAMLError`` as
    ``safe_load`` does.
    """
    import yaml

    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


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
            doc = load_yaml(text)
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
