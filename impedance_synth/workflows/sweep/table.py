"""The results table of a sweep: one flat row per finished point, written as CSV."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import yaml

from impedance_synth.core.jsonio import atomic_write

__all__ = ["summarize", "point_row", "write_table"]


def summarize(doc: dict | None) -> dict:
    """Flat numbers of a result document: its scalar fields and the gains per coordinate."""
    if not doc:
        return {}
    out: dict[str, Any] = {}
    for k, v in doc.items():
        if k in ("name", "method", "spec_dir", "description"):
            continue
        if v is None or isinstance(v, (bool, int, float, str)):
            out[f"result.{k}"] = v
    labels = doc.get("labels") or []
    gains = doc.get("gains") or {}
    for g in ("k", "b"):
        vec = gains.get(g)
        if isinstance(vec, list):
            for i, x in enumerate(vec):
                lab = labels[i] if i < len(labels) else str(i + 1)
                out[f"{g}[{lab}]"] = x
    timing = doc.get("timing") or {}
    for t in ("total_s", "solver_s"):
        if isinstance(timing.get(t), (int, float)):
            out[f"result.timing.{t}"] = timing[t]
    return out


def point_row(record: dict, paths: list[str]) -> dict:
    """One row of the table: a point's number, key, parameters (``paths``; a list as flow YAML), status and
    `summarize` of its result."""
    row = {"index": record["index"], "key": record["key"]}
    for p in paths:
        v = record["params"].get(p)
        row[p] = v if isinstance(v, (int, float, str, bool)) or v is None else yaml.safe_dump(
            v, default_flow_style=True).strip()
    row.update(status=record["status"], passed=record.get("passed"), reason=record.get("reason", ""))
    row.update(record.get("summary") or {})
    row["time_s"] = record.get("time_s")
    return row


def write_table(path: str | Path, rows: list[dict]) -> Path:
    """Write rows (dicts) as CSV, atomically; columns in order of first appearance."""
    cols: list[str] = []
    for r in rows:
        for c in r:
            if c not in cols:
                cols.append(c)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: ("" if r.get(c) is None else r.get(c)) for c in cols})
    return atomic_write(Path(path), buf.getvalue())
