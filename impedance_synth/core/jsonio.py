"""JSON-ready values, result files written atomically, and every input file read strictly.

`plain` turns numpy values into JSON-ready Python (non-finite floats become None
unless asked to keep them); `atomic_write` writes any file through a temporary file
renamed into place, so a failed run never leaves a partial file; `write_json` writes
a result with it.

Every file the package reads (specs, results, gains, region and scenario files) goes
through `read_text` (UTF-8 text, not a binary file) and `load_yaml` or `load_json`, which
refuse what Python's parsers accept silently: a key given twice in one mapping (the last
would win), and numbers that are not finite or beyond `MAX_NUMBER` (NaN, ±inf, ``1e999``,
an integer of 400 digits).  Each refusal is one line naming the file, the line and the field.
`read_json` reads a result (JSON, or YAML for hand-written gains) with them.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from impedance_synth.core.errors import SpecError
from impedance_synth.core.ranges import MAX_NUMBER, MAX_NUMBER_TEXT

__all__ = ["plain", "atomic_write", "write_json", "read_text", "load_yaml", "load_json", "read_json", "MAX_NUMBER",
           "MAX_NUMBER_TEXT"]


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


def read_text(path: str | Path, what: str = "file") -> str:
    """The text of a UTF-8 file (a spec, result, gains, region or scenario file).

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is, for messages ("spec", "result", ...).

    Returns
    -------
    str
        The text, a leading byte-order mark removed.

    Raises
    ------
    SpecError
        The file cannot be read, or is not text: bytes that are not UTF-8 or a NUL byte (a
        binary file given by mistake); the message names the file and the first such byte.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise SpecError(f"cannot read {what} {str(path)!r}: {e.strerror}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise SpecError(f"{path.name}: not a text file: byte 0x{data[e.start]:02x} at offset {e.start} is not "
                        f"UTF-8 (a {what} is a UTF-8 text file)") from None
    nul = text.find("\x00")
    if nul >= 0:
        raise SpecError(f"{path.name}: not a text file: a NUL byte at offset {nul} (a {what} is a UTF-8 text "
                        f"file)")
    return text


def _joined(path: str, part: str | int) -> str:
    """``path`` one level down: ``.key`` (or ``key`` at the top), ``[i]`` numbered from 1."""
    if isinstance(part, int):
        return f"{path}[{part + 1}]"
    return f"{path}.{part}" if path else str(part)


def _number_text(token: str) -> str:
    return token if len(token) <= 24 else f"a number of {len(token)} characters ({token[:12]}…)"


def _too_large(token: str) -> str:
    return f"{_number_text(token)} is beyond ±{MAX_NUMBER:g}, larger than any quantity of an input"


def _refused(source: str, line: int | None, path: str, message: str) -> SpecError:
    where = f"line {line}: " if line is not None else ""
    return SpecError(f"{source}: {where}{path + ': ' if path else ''}{message}")


# --------------------------------------------------------------------------- YAML
def _yaml_loader():
    """libyaml's safe loader (or PyYAML's own, where it was built without libyaml) that refuses
    a key given twice in one mapping, and numbers that are not finite or beyond `MAX_NUMBER`."""
    import yaml
    from yaml.nodes import MappingNode

    base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    merge = "tag:yaml.org,2002:merge"

    class StrictLoader(base):
        source = "YAML"
        text = ""

        def construct_mapping(self, node, deep=False):
            if isinstance(node, MappingNode):
                seen = {}
                for key_node, _ in node.value:
                    if key_node.tag == merge:  # keys merged from an anchor may be overridden: YAML's rule
                        continue
                    key = self.construct_object(key_node, deep=True)
                    try:
                        first = seen.setdefault(key, key_node)
                    except TypeError:  # an unhashable key: the base class reports it
                        continue
                    if first is not key_node:
                        raise self.refused(key_node, f"duplicate key {key!r} (first at line "
                                                     f"{first.start_mark.line + 1})", parent=node)
            return super().construct_mapping(node, deep=deep)

        def construct_yaml_int(self, node):
            self.check_length(node)
            try:
                value = super().construct_yaml_int(node)
            except ValueError:  # Python's limit of 4300 digits in int(str)
                value = None
            if value is None or abs(value) > MAX_NUMBER:
                raise self.refused(node, _too_large(node.value))
            return value

        def construct_yaml_float(self, node):
            self.check_length(node)
            value = super().construct_yaml_float(node)
            if abs(value) <= MAX_NUMBER:
                return value
            if node.value.lower().lstrip("+-") in (".inf", ".nan"):
                raise self.refused(node, f"{node.value} is not a finite number (NaN and infinities are refused "
                                         f"in every input)")
            raise self.refused(node, _too_large(node.value))

        def check_length(self, node) -> None:
            if len(node.value) > MAX_NUMBER_TEXT:
                raise self.refused(node, f"{_number_text(node.value)}: a number written with more than "
                                         f"{MAX_NUMBER_TEXT} characters")

        def refused(self, node, message: str, parent=None) -> SpecError:
            return _refused(self.source, node.start_mark.line + 1, _yaml_path(self.text, parent or node), message)

    StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)
    StrictLoader.add_constructor("tag:yaml.org,2002:float", StrictLoader.construct_yaml_float)
    return StrictLoader


_LOADER = None


def _yaml_path(text: str, target) -> str:
    """The path (``synthesis.gain_limits``, ``poses[2][1]``) of the node of ``text`` that starts
    where ``target`` does; "" at the top.  Used for messages only: it composes the text again."""
    import yaml

    want = (target.start_mark.line, target.start_mark.column)
    try:
        root = yaml.compose(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError:
        return ""
    stack = [(root, "")]
    while stack:
        node, path = stack.pop()
        if node is None:
            continue
        if (node.start_mark.line, node.start_mark.column) == want and type(node) is type(target):
            return path
        if isinstance(node, yaml.MappingNode):
            stack += [(v, _joined(path, str(k.value))) for k, v in node.value]
        elif isinstance(node, yaml.SequenceNode):
            stack += [(v, _joined(path, i)) for i, v in enumerate(node.value)]
    return ""


def _yaml_error_text(e) -> str:
    """A PyYAML error on one line: where, and what is wrong."""
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None) or str(e)
    context = getattr(e, "context", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return where + " ".join(str(problem).split()) + (f" ({' '.join(str(context).split())})" if context else "")


def load_yaml(text: str, source: str = "YAML") -> Any:
    """The document of a YAML text, by libyaml's safe parser where PyYAML was built with it.

    The same safe constructors as ``yaml.safe_load`` (no Python objects), and the same
    documents, except that a mapping holding a key twice and a number that is not finite or
    beyond `MAX_NUMBER` (``.nan``, ``.inf``, ``1.0e+200``, an integer of 400 digits, a literal of
    more than `MAX_NUMBER_TEXT` characters) are refused: a
    second ``gamma:`` would otherwise silently replace the first.  Keys merged from an anchor
    (``<<: *base``) may still be overridden, as YAML says.  The C parser reads a spec of 10⁴
    poses in 0.32 s where the pure-Python one takes 2.15 s (measured); the checks run in
    Python on the mappings and numbers only.

    Parameters
    ----------
    text : str
    source : str
        The file's name, for messages.

    Raises
    ------
    SpecError
        On one line: ``source``, the line, the path of the field (``synthesis.structure``,
        ``poses[2][1]``) and what is wrong; or ``not valid YAML`` with PyYAML's reason.
    """
    import yaml

    global _LOADER
    if _LOADER is None:
        _LOADER = _yaml_loader()
    loader = _LOADER(text)
    loader.source, loader.text = source, text
    try:
        return loader.get_single_data()
    except yaml.YAMLError as e:
        raise SpecError(f"{source}: not valid YAML: {_yaml_error_text(e)}") from None
    except RecursionError:
        raise SpecError(f"{source}: not valid YAML: nested too deeply") from None
    finally:
        loader.dispose()


# --------------------------------------------------------------------------- JSON
class _Refusal(Exception):
    """Raised inside `json.loads` by the hooks of `load_json`; located afterwards."""


def _unique_pairs(pairs: list) -> dict:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise _Refusal
    return out


def _no_constant(token: str):
    raise _Refusal


def _finite_float(token: str) -> float:
    if len(token) > MAX_NUMBER_TEXT:
        raise _Refusal
    value = float(token)
    if not abs(value) <= MAX_NUMBER:
        raise _Refusal
    return value


def _bounded_int(token: str) -> int:
    if len(token) > MAX_NUMBER_TEXT:  # before int() refuses 4300 digits with a traceback
        raise _Refusal
    value = int(token)
    if abs(value) > MAX_NUMBER:
        raise _Refusal
    return value


_JSON_WS = re.compile(r"[ \t\n\r]*")
_JSON_NUMBER = re.compile(r"-?(?:0|[1-9][0-9]*)(\.[0-9]+)?([eE][-+]?[0-9]+)?")


def _json_refusal(text: str, source: str, first_line: int = 1) -> SpecError:
    """The `SpecError` for the first duplicate key or non-finite number of a JSON text that
    `json.loads` parses otherwise: its line and the path of its field (messages only)."""
    decoder = json.JSONDecoder()

    class Found(Exception):
        pass

    def refuse(i: int, path: str, message: str) -> Found:
        return Found(_refused(source, line(i), path, message))

    def line(i: int) -> int:
        return text.count("\n", 0, i) + first_line

    def ws(i: int) -> int:
        return _JSON_WS.match(text, i).end()

    def value(i: int, path: str) -> int:
        i = ws(i)
        c = text[i:i + 1]
        if c == "{":
            i, seen = ws(i + 1), {}
            if text[i:i + 1] == "}":
                return i + 1
            while True:
                key, j = json.decoder.scanstring(text, i + 1)
                if key in seen:
                    raise refuse(i, path, f"duplicate key {key!r} (first at line {line(seen[key])})")
                seen[key] = i
                i = ws(value(ws(j) + 1, _joined(path, key)))
                if text[i] == "}":
                    return i + 1
                i = ws(i + 1)
        if c == "[":
            i, k = ws(i + 1), 0
            if text[i:i + 1] == "]":
                return i + 1
            while True:
                i = ws(value(i, _joined(path, k)))
                k += 1
                if text[i] == "]":
                    return i + 1
                i += 1
        for token in ("NaN", "Infinity", "-Infinity"):
            if text.startswith(token, i):
                raise refuse(i, path, f"{token} is not a finite number (NaN and infinities are refused in every "
                                      f"input)")
        m = _JSON_NUMBER.match(text, i)
        if m and m.end() > i:
            token = m.group()
            if len(token) > MAX_NUMBER_TEXT:
                raise refuse(i, path, f"{_number_text(token)}: a number written with more than "
                                      f"{MAX_NUMBER_TEXT} characters")
            try:
                (_finite_float if (m.group(1) or m.group(2)) else _bounded_int)(token)
            except _Refusal:
                raise refuse(i, path, _too_large(token)) from None
            return m.end()
        return decoder.raw_decode(text, i)[1]  # a string, true, false or null

    try:
        value(0, "")
    except Found as e:
        return e.args[0]
    except (RecursionError, ValueError, IndexError):  # a text json.loads reads: not met
        pass
    return SpecError(f"{source}: holds a duplicate key, or a number that is not finite or beyond ±{MAX_NUMBER:g}")


def load_json(text: str, source: str = "JSON", *, first_line: int = 1) -> Any:
    """The document of a JSON text; a key given twice in one object, ``NaN``, ``Infinity`` and
    numbers beyond `MAX_NUMBER` (``1e200``, 400-digit integers) are refused.

    Python's `json` reads all of these (the last key wins; the constants become floats), and
    the package never writes them (`plain`); in a file they are a hand edit or a tampering.

    Parameters
    ----------
    text : str
    source : str
        The file's name, for messages.
    first_line : int
        The line of the file that ``text`` starts on (a line of a JSON-lines file).

    Raises
    ------
    SpecError
        On one line: ``source``, the line, the path of the field and what is wrong; or
        ``not valid JSON`` with the decoder's reason.
    """
    try:
        return json.loads(text, object_pairs_hook=_unique_pairs, parse_constant=_no_constant,
                          parse_float=_finite_float, parse_int=_bounded_int)
    except _Refusal:
        raise _json_refusal(text, source, first_line) from None
    except json.JSONDecodeError as e:
        raise SpecError(f"{source}: not valid JSON: {e}") from None
    except RecursionError:
        raise SpecError(f"{source}: not valid JSON: nested too deeply") from None


def read_json(path: str | Path) -> dict:
    """Read a result (JSON, or YAML for hand-written gains) as a dict (`load_json`, `load_yaml`)."""
    path = Path(path)
    text = read_text(path, "result")
    doc = load_yaml(text, path.name) if path.suffix in (".yaml", ".yml") else load_json(text, path.name)
    if not isinstance(doc, dict):
        raise SpecError(f"{path.name}: expected a JSON object with fields spec, gains, gamma")
    return doc
