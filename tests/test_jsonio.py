"""JSON-ready values and atomic files (impedance_synth.core.jsonio)."""

import json
import math
import os
import stat

import numpy as np
import pytest

from impedance_synth.core.jsonio import atomic_write, plain, read_json, write_json
from impedance_synth.workflows.parallel import RecordLog, stable_key


def test_plain_turns_numpy_into_python_and_nonfinite_into_none():
    doc = {"a": np.array([[1.0, np.inf], [np.nan, -2.5]]), "b": (np.int64(3), np.bool_(True)), 7: np.float32(0.5),
           "c": [float("-inf"), "text", None]}
    out = plain(doc)
    assert out == {"a": [[1.0, None], [None, -2.5]], "b": [3, True], "7": 0.5, "c": [None, "text", None]}
    assert type(out["b"][0]) is int and type(out["b"][1]) is bool and type(out["7"]) is float
    json.dumps(out, allow_nan=False)  # strict JSON


def test_plain_keeps_nonfinite_on_request():
    out = plain({"x": np.array([np.inf, np.nan, 1.0])}, keep_nonfinite=True)
    assert out["x"][0] == math.inf and math.isnan(out["x"][1]) and out["x"][2] == 1.0


def test_record_log_and_keys_use_the_same_rules(tmp_path):
    with RecordLog(tmp_path / "r.jsonl") as log:
        log.append({"key": "k", "v": np.array([1.0, np.inf]), "n": np.int32(2)})
    assert json.loads((tmp_path / "r.jsonl").read_text()) == {"key": "k", "v": [1.0, None], "n": 2}
    # a non-finite float hashes like null, numpy like Python
    assert stable_key({"a": np.float64(np.nan), "b": np.array([1, 2])}) == stable_key({"a": None, "b": [1, 2]})


def _mode(path):
    return stat.S_IMODE(path.stat().st_mode)


def test_atomic_write_text_bytes_and_callable(tmp_path):
    mask = os.umask(0o022)
    try:
        p = atomic_write(tmp_path / "sub" / "a.csv", "x,y\r\n1,2\n")
        assert p.read_bytes() == b"x,y\r\n1,2\n" and _mode(p) == 0o644
        assert atomic_write(tmp_path / "b.bin", b"\x00\x01").read_bytes() == b"\x00\x01"
        seen = []
        q = atomic_write(tmp_path / "c.png", lambda tmp: (seen.append(tmp), tmp.write_bytes(b"png")))
        assert q.read_bytes() == b"png" and seen[0].suffix == ".png" and seen[0].parent == tmp_path
        os.umask(0o077)
        assert _mode(write_json(tmp_path / "d.json", {"g": np.float64(2.0)})) == 0o600
    finally:
        os.umask(mask)
    assert read_json(tmp_path / "d.json") == {"g": 2.0}
    assert sorted(f.name for f in tmp_path.iterdir()) == ["b.bin", "c.png", "d.json", "sub"]  # no temporary files


def test_atomic_write_leaves_the_old_file_on_failure(tmp_path):
    p = tmp_path / "keep.txt"
    p.write_text("old")

    def boom(tmp):
        tmp.write_text("partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(p, boom)
    assert p.read_text() == "old"
    assert [f.name for f in tmp_path.iterdir()] == ["keep.txt"]  # no temporary file left
