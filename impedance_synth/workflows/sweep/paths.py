"""Paths into a spec: ``synthesis.gain_limits.k_max``, ``disturbance.W1[2]``, ``poses[1][2]``.

Keys separated by dots walk down mappings; ``[i]`` picks entry i of a list, numbered from 1
as the project numbers poses and joints.
"""

from __future__ import annotations

import re
from typing import Any

from impedance_synth.core.errors import InputError, SpecError

__all__ = ["parse_path", "get_path", "set_path"]

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\s*-?\d+\s*\])*)")
_INDEX = re.compile(r"\[\s*(-?\d+)\s*\]")


def parse_path(path: str) -> list[str | int]:
    """Split ``a.b[2].c`` into ``["a", "b", 1, "c"]`` (list indices 0-based in the result).

    Raises
    ------
    InputError
        Bad syntax, or an index below 1 (indices are numbered from 1).
    """
    if not isinstance(path, str) or not path.strip():
        raise InputError(f"a parameter path must be a non-empty string, got {path!r}")
    out: list[str | int] = []
    for part in path.strip().split("."):
        m = _TOKEN.fullmatch(part.strip())
        if not m:
            raise InputError(
                f"{path!r}: {part!r} is not a field name optionally followed by [i] (e.g. disturbance.W1[2])"
            )
        out.append(m.group(1))
        for idx in _INDEX.findall(m.group(2)):
            i = int(idx)
            if i < 1:
                raise InputError(f"{path!r}: list entries are numbered from 1, got [{i}]")
            out.append(i - 1)
    return out


def _where(tokens: list[str | int], upto: int) -> str:
    s = ""
    for t in tokens[:upto]:
        s += f"[{t + 1}]" if isinstance(t, int) else (f".{t}" if s else t)
    return s or "(spec)"


def get_path(doc: Any, path: str) -> Any:
    """The value at ``path`` in ``doc`` (`SpecError` naming the path if it is not there)."""
    tokens = parse_path(path)
    cur = doc
    for j, t in enumerate(tokens):
        if isinstance(t, int):
            if not isinstance(cur, list) or t >= len(cur):
                raise SpecError(f"{path}: {_where(tokens, j)} has no entry [{t + 1}]")
        elif not isinstance(cur, dict) or t not in cur:
            raise SpecError(f"{path}: {_where(tokens, j)} has no field {t!r}")
        cur = cur[t]
    return cur


def set_path(doc: dict, path: str, value: Any) -> None:
    """Set ``path`` in ``doc`` to ``value`` in place (mappings on the way are created).

    Raises
    ------
    SpecError
        An index beyond a list, an index into something that is not a list, or a field
        of something that is not a mapping; the message names the path.
    """
    try:
        tokens = parse_path(path)
    except InputError as e:
        raise SpecError(str(e)) from None
    cur: Any = doc
    for j, t in enumerate(tokens):
        last = j == len(tokens) - 1
        here = _where(tokens, j)
        if isinstance(t, int):
            if not isinstance(cur, list):
                kind = "missing" if cur is None else f"a {type(cur).__name__}, not a list"
                raise SpecError(f"{path}: {here} is {kind}; [{t + 1}] does not apply")
            if t >= len(cur):
                raise SpecError(f"{path}: {here} has {len(cur)} entries; there is no [{t + 1}]")
        else:
            if not isinstance(cur, dict):
                raise SpecError(f"{path}: {here} is a {type(cur).__name__}, not a mapping with field {t!r}")
            if not last and cur.get(t) is None:
                if isinstance(tokens[j + 1], int):
                    raise SpecError(f"{path}: {_where(tokens, j + 1)} is missing; [{tokens[j + 1] + 1}] does not apply")
                cur[t] = {}
        if last:
            cur[t] = value
        else:
            cur = cur[t]
