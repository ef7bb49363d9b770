"""A tamper corpus for result files: every stored field edited in turn.

``verify`` must catch each edit: either it rejects the file as malformed or as disagreeing
with its spec (``SpecError``, exit 2), or a claim fails (exit 1).  The edits are large
against any tolerance (a number moves by 10 % of its size, at least 0.1), so a field that
survives its edit is a field that ``verify`` does not check.
"""

from __future__ import annotations

import copy
import random
from collections.abc import Callable, Iterable, Iterator

from impedance_synth.core.errors import SpecError

__all__ = ["leaves", "tampered", "edit_value", "caught", "survivors"]


def leaves(doc, path: tuple = ()) -> Iterator[tuple[tuple, object]]:
    """Every leaf (number, string, bool, None) of a JSON tree, with its key path."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from leaves(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from leaves(v, path + (i,))
    else:
        yield path, doc


def edit_value(v):
    """A value a careless or malicious edit could leave: clearly different from ``v``."""
    if isinstance(v, bool):
        return not v
    if isinstance(v, (int, float)):
        return v + 0.1 * max(abs(v), 1.0)
    if isinstance(v, str):
        return v + " (edited)"
    if v is None:
        return 1.0
    raise TypeError(type(v))


def path_text(path: tuple) -> str:
    """``("poses", 1, "q", 0)`` → ``poses[2].q[1]`` (entries numbered from 1)."""
    out = ""
    for p in path:
        out += f"[{p + 1}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def tampered(doc: dict, *, skip: tuple[str, ...] = (), per_list: int = 3, seed: int = 0
             ) -> Iterator[tuple[str, dict]]:
    """Copies of ``doc`` with one leaf edited, for every leaf outside ``skip``.

    Leaves under a path that starts with one of ``skip`` (text form, e.g. ``"timing"``) are
    left alone.  Of the leaves of one list (a vector or a matrix, flattened) the first, the
    last and ``per_list`` chosen at random are edited, which keeps the corpus small for
    7-DoF certificates while every list is still hit.
    """
    rng = random.Random(seed)
    groups: dict[tuple, list[tuple]] = {}
    for path, _ in leaves(doc):
        text = path_text(path)
        if any(text == s or text.startswith(s + ".") or text.startswith(s + "[") for s in skip):
            continue
        # group the leaves of one list (and of lists of lists) under the list's own key path
        first_int = next((i for i, p in enumerate(path) if isinstance(p, int)), None)
        key = path if first_int is None else path[:first_int] + ("[]",) + tuple(
            p for p in path[first_int:] if not isinstance(p, int))
        groups.setdefault(key, []).append(path)
    for key, paths in groups.items():
        chosen = paths if len(paths) <= per_list + 2 else (
            [paths[0], paths[-1]] + rng.sample(paths[1:-1], per_list))
        for path in chosen:
            d = copy.deepcopy(doc)
            node = d
            for p in path[:-1]:
                node = node[p]
            node[path[-1]] = edit_value(node[path[-1]])
            yield path_text(path), d


def caught(verify: Callable[[dict], object], doc: dict) -> bool:
    """True if ``verify`` rejects ``doc`` (SpecError) or returns a report that does not pass."""
    try:
        return not verify(doc).passed
    except SpecError:
        return True


def survivors(edits: Iterable[tuple[str, dict]], verify: Callable[[dict], object]) -> list[str]:
    """The paths of the edits (``tampered``'s pairs) that ``verify`` does not catch."""
    return [path for path, doc in edits if not caught(verify, doc)]
