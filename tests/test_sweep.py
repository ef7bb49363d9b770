"""Sweeps: paths into a spec, ranges, persistence and resume, failures recorded, local and remote Dask."""

import copy
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import impedance_synth.methods.hinf.method as hinf_run
from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.workflows.parallel import RecordLog, RunLockedError, stable_key
from impedance_synth.methods.schema import parse_spec
from impedance_synth.workflows.sweep import get_path, load_sweep, parse_path, run_sweep, set_path, split_sweep, sweep_points
from paths import PROBLEMS

runner = CliRunner()
#: another Dask cluster on this machine may hold the default HTTP port; ours then picks another
pytestmark = pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")


def two_link(**sweep):
    doc = yaml.safe_load((PROBLEMS / "larby_two_link_gamma10.yaml").read_text())
    doc["sweep"] = sweep
    return doc


@pytest.fixture
def count_solves(monkeypatch):
    """Count the designs computed (the worker threads call spec.run.solve)."""
    calls = []
    orig = hinf_run.solve

    def counting(spec, *a, **k):
        calls.append(spec["gamma"] if isinstance(spec, dict) else spec.gamma)
        return orig(spec, *a, **k)

    monkeypatch.setattr(hinf_run, "solve", counting)
    return calls


def lines(path):
    return [json.loads(x) for x in Path(path).read_text().splitlines()]


# ------------------------------------------------------------------------------------ paths


def test_paths_are_one_based():
    assert parse_path("disturbance.W1[2]") == ["disturbance", "W1", 1]
    assert parse_path("poses[1][2]") == ["poses", 0, 1]
    doc = {"disturbance": {"W1": [1.0, 10.0]}, "poses": [[0.0, 1.0]]}
    set_path(doc, "disturbance.W1[2]", 20.0)
    set_path(doc, "poses[1][2]", 0.5)
    set_path(doc, "synthesis.gain_limits.k_max", 100.0)  # mappings on the way are created
    assert doc["disturbance"]["W1"] == [1.0, 20.0] and doc["poses"] == [[0.0, 0.5]]
    assert get_path(doc, "synthesis.gain_limits.k_max") == 100.0


@pytest.mark.parametrize("path, value, match", [
    ("disturbance.W1[3]", 1.0, r"disturbance\.W1 has 2 entries; there is no \[3\]"),
    ("gamma[1]", 1.0, r"gamma is a float, not a list"),
    ("gamma.x", 1.0, r"gamma is a float, not a mapping"),
    ("poses[0]", 1.0, r"numbered from 1"),
    ("disturbance..W1", 1.0, r"not a field name"),
])
def test_bad_paths_are_named(path, value, match):
    doc = {"gamma": 10.0, "disturbance": {"W1": [1.0, 10.0]}, "poses": [[0.0, 1.0]]}
    with pytest.raises(SpecError, match=match):
        set_path(doc, path, value)


# ------------------------------------------------------------------------------------ ranges


def test_ranges_and_modes():
    base, sw = split_sweep(two_link(mode="grid", parameters={
        "gamma": {"logspace": {"start": 0.05, "stop": 20, "num": 4}},
        "disturbance.W1[2]": [5.0, 10.0]}))
    assert "sweep" not in base
    pts = sweep_points(base, sw, validate=parse_spec)
    assert len(pts) == 8 and [p.index for p in pts] == list(range(1, 9))
    gammas = sorted({p.params["gamma"] for p in pts})
    np.testing.assert_allclose(gammas, [0.05, 0.05 * 400 ** (1 / 3), 0.05 * 400 ** (2 / 3), 20.0], rtol=1e-12)
    assert gammas[0] == 0.05 and gammas[-1] == 20.0  # both ends exact
    assert pts[0].params == {"gamma": 0.05, "disturbance.W1[2]": 5.0}  # first parameter slowest
    assert pts[1].params == {"gamma": 0.05, "disturbance.W1[2]": 10.0}
    assert pts[1].spec["disturbance"]["W1"] == [1.0, 10.0] and pts[0].spec["disturbance"]["W1"] == [1.0, 5.0]
    assert len({p.key for p in pts}) == 8
    # keys are a stable hash of the point's spec: the same in another run
    assert [p.key for p in sweep_points(base, sw)] == [p.key for p in pts]
    assert pts[3].key == stable_key(pts[3].spec)

    base, sw = split_sweep(two_link(mode="zip", parameters={
        "gamma": {"linspace": {"start": 1, "stop": 3, "num": 3}}, "poses[2][1]": [0.0, 0.1, "pi/10"]}))
    pts = sweep_points(base, sw, validate=parse_spec)
    assert [p.params["gamma"] for p in pts] == [1.0, 2.0, 3.0]
    assert [p.spec["poses"][1][0] for p in pts] == [0.0, 0.1, "pi/10"]


@pytest.mark.parametrize("sweep, match", [
    ({"parameters": {"gamma": {"logspace": {"start": 0, "stop": 1, "num": 3}}}},
     r"sweep\.parameters\.gamma\.logspace\.start"),
    ({"parameters": {"gamma": {"values": [1], "linspace": {"start": 1, "stop": 2, "num": 2}}}}, "exactly one"),
    ({"parameters": {"gamma": [1, 2], "disturbance.W2[1]": [1]}, "mode": "zip"}, "equal length"),
    ({"parameters": {"gamma": [1]}, "modes": "grid"}, r"sweep\.modes: unknown field"),
    ({"parameters": {}}, r"sweep\.parameters"),
    ({"parameters": {"gamma": [1, 1]}}, "same spec as sweep point 1"),
    ({"parameters": {"gamma": [1.0, -2.0]}}, r"(?s)sweep point 2 \(gamma = -2\.0\).*gamma: gamma must be positive"),
    ({"parameters": {"disturbance.W1[5]": [1.0]}}, r"W1 has 2 entries"),
])
def test_bad_sweep_sections_are_named(sweep, match, tmp_path):
    with pytest.raises(SpecError, match=match):
        run_sweep(two_link(**sweep), tmp_path, progress=False)
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("name, n, lo, hi", [("sweep_two_link_gamma.yaml", 25, 0.05, 20.0),
                                             ("sweep_iiwa14_gamma.yaml", 25, 0.3, 100.0)])
def test_shipped_sweeps_strip_their_section(name, n, lo, hi):
    """The method's schema forbids unknown fields: every point must parse once sweep: is removed."""
    base, sw, _ = load_sweep(PROBLEMS / name)
    with pytest.raises(SpecError, match="sweep: unknown field"):
        parse_spec(yaml.safe_load((PROBLEMS / name).read_text()))
    pts = sweep_points(base, sw, validate=parse_spec)
    g = [p.params["gamma"] for p in pts]
    assert len(pts) == n and g[0] == lo and g[-1] == hi and np.all(np.diff(np.log(g)) > 0)


# ------------------------------------------------------------------------------------ runs


def test_interrupted_sweep_resumes_without_repeating(client, wait_idle, tmp_path, count_solves):
    spec = two_link(parameters={"gamma": {"logspace": {"start": 0.5, "stop": 20, "num": 6}}})

    class Killed(Exception):
        pass

    seen = []

    def kill_after_two(rec):
        seen.append(rec["key"])
        if len(seen) == 2:
            raise Killed

    with pytest.raises(Killed):
        run_sweep(spec, tmp_path, client=client, progress=False, on_point=kill_after_two)
    first = lines(tmp_path / "larby_two_link_gamma10.points.jsonl")
    assert [r["key"] for r in first] == seen  # persisted as they finished
    assert not (tmp_path / "larby_two_link_gamma10.sweep.csv").exists()  # the table waits for the end

    wait_idle()
    count_solves.clear()
    res = run_sweep(spec, tmp_path, client=client, progress=False)
    assert res.skipped == 2 and res.computed == 4 and res.complete
    done_gammas = {r["params"]["gamma"] for r in first}
    assert len(count_solves) == 4 and not done_gammas & set(count_solves)  # none computed twice
    recs = lines(tmp_path / "larby_two_link_gamma10.points.jsonl")
    keys = [r["key"] for r in recs]
    assert len(keys) == len(set(keys)) == 6  # none missing, none twice
    assert set(keys) == {p.key for p in res.points}
    rows = list(csv.DictReader((tmp_path / "larby_two_link_gamma10.sweep.csv").open()))
    assert [float(r["gamma"]) for r in rows] == [p.params["gamma"] for p in res.points]
    assert all(r["status"] == "solved" and r["passed"] == "True" for r in rows)
    assert (tmp_path / "larby_two_link_gamma10.gamma.png").stat().st_size > 0

    # a third run computes nothing
    count_solves.clear()
    again = run_sweep(spec, tmp_path, client=client, progress=False, plots=False)
    assert again.computed == 0 and again.skipped == 6 and count_solves == []


def test_points_agree_with_a_direct_solve_and_verify(client, tmp_path):
    """A sweep point is the base spec with its value set: same gains as solving that spec directly."""
    spec = two_link(parameters={"disturbance.W1[2]": [5.0, 20.0]})
    res = run_sweep(spec, tmp_path, client=client, progress=False, plots=False)
    for p, rec in zip(res.points, res.records):
        doc = json.loads((tmp_path / rec["result_file"]).read_text())
        direct = copy.deepcopy(spec)
        del direct["sweep"]
        direct["disturbance"]["W1"][1] = p.params["disturbance.W1[2]"]
        ref = hinf_run.solve(direct, None)
        np.testing.assert_allclose(doc["gains"]["k"], ref.k, rtol=1e-9)
        np.testing.assert_allclose(doc["gains"]["b"], ref.b, rtol=1e-9)
        assert doc["spec"]["disturbance"]["W1"] == [1.0, p.params["disturbance.W1[2]"]]
        assert hinf_run.verify(doc).passed  # the stored document re-verifies from scratch
        assert rec["summary"]["result.worst_hinf_norm"] == pytest.approx(ref.worst_hinf_norm, rel=1e-9)


def test_failing_points_are_recorded_and_the_rest_go_on(client, tmp_path):
    """γ = 0.01 is out of reach with k, b ≤ 10 (min γ ≈ 1.59 under these limits); q2 = 0 is singular."""
    spec = two_link(mode="zip", parameters={"gamma": [0.01, 5.0, 5.0], "poses[2][2]": ["pi/2", "pi/2", 0.0]})
    spec["synthesis"]["gain_limits"] = {"k_max": 10.0, "b_max": 10.0}
    res = run_sweep(spec, tmp_path, client=client, progress=False)
    assert res.complete
    st = [r["status"] for r in res.records]
    assert st == ["infeasible", "solved", "singular_pose"]
    assert "infeasible" in res.records[0]["reason"] and res.records[0]["passed"] is None
    assert "pose 2" in res.records[2]["reason"] and "condition number" in res.records[2]["reason"]
    assert res.records[1]["passed"] is True
    assert max(res.records[1]["summary"]["k[ee.x]"], res.records[1]["summary"]["k[ee.y]"]) <= 10.0 * (1 + 1e-6)
    rows = list(csv.DictReader((tmp_path / "larby_two_link_gamma10.sweep.csv").open()))
    assert [r["status"] for r in rows] == st and rows[0]["reason"].startswith("LMI 2")
    # failures are finished points: a rerun does not try them again
    assert run_sweep(spec, tmp_path, client=client, progress=False, plots=False).computed == 0


def test_cut_last_line_is_dropped_and_redone(client, tmp_path, count_solves):
    spec = two_link(parameters={"gamma": [2.0, 4.0, 8.0]})
    run_sweep(spec, tmp_path, client=client, progress=False, plots=False)
    path = tmp_path / "larby_two_link_gamma10.points.jsonl"
    text = path.read_text().splitlines(keepends=True)
    path.write_text("".join(text[:2]) + text[2][: len(text[2]) // 2])  # killed while writing line 3
    count_solves.clear()
    res = run_sweep(spec, tmp_path, client=client, progress=False, plots=False)
    assert res.computed == 1 and res.skipped == 2 and count_solves == [8.0]
    assert len(lines(path)) == 3 and path.read_text().endswith("\n")


def test_second_writer_is_refused(tmp_path):
    spec = two_link(parameters={"gamma": [2.0]})
    with RecordLog(tmp_path / "larby_two_link_gamma10.points.jsonl"):
        with pytest.raises(RunLockedError, match="another run"):
            run_sweep(spec, tmp_path, progress=False)


def test_scheduler_address_path(cluster, tmp_path, count_solves):
    """The same run through a client that connects to a scheduler by address."""
    spec = two_link(parameters={"gamma": [3.0, 6.0]})
    res = run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address, progress=False, plots=False)
    assert res.complete and res.computed == 2 and sorted(count_solves) == [3.0, 6.0]
    with pytest.raises(ValueError, match="workers"):
        run_sweep(spec, tmp_path / "x", scheduler=cluster.scheduler_address, workers=2, progress=False)


def test_cli_sweep_through_scheduler(cluster, tmp_path):
    spec_path = tmp_path / "s.yaml"
    spec_path.write_text(yaml.safe_dump(two_link(name="cli_sweep", parameters={"gamma": [1.0, 10.0]})))
    out = tmp_path / "out"
    res = runner.invoke(app, ["sweep", str(spec_path), "-o", str(out), "--scheduler", cluster.scheduler_address,
                              "-q"])
    assert res.exit_code == 0, res.output
    assert (out / "cli_sweep.sweep.csv").exists() and (out / "cli_sweep.gamma.png").exists()
    assert "2 point(s) computed" in res.output


def test_cli_bad_sweep_exits_2_and_writes_nothing(tmp_path):
    spec_path = tmp_path / "s.yaml"
    spec_path.write_text(yaml.safe_dump(two_link(parameters={"gamma": {"logspace": {"start": 1, "num": 3}}})))
    out = tmp_path / "out"
    res = runner.invoke(app, ["sweep", str(spec_path), "-o", str(out)])
    assert res.exit_code == 2
    assert "sweep.parameters.gamma.logspace.stop: missing field" in res.output
    assert not out.exists()


@pytest.mark.slow
def test_local_cluster_in_processes(tmp_path):
    """The default path: a LocalCluster of worker processes started and shut down by the run."""
    from impedance_synth.workflows.parallel import dask_client

    spec = two_link(parameters={"gamma": [2.0, 20.0]})
    res = run_sweep(spec, tmp_path, workers=1, progress=False, plots=False)
    assert res.complete and res.computed == 2
    assert all(r["status"] == "solved" and r["passed"] for r in res.records)
    with dask_client(workers=1) as c:  # processes, one core each
        info = c.scheduler_info()["workers"]
        assert len(info) == 1 and next(iter(info.values()))["nthreads"] == 1


@pytest.mark.slow
def test_killed_process_resumes(cluster, tmp_path, count_solves):
    """SIGKILL the command mid-run (its tasks run on the test's cluster), then rerun it."""
    spec_path = tmp_path / "s.yaml"
    spec = two_link(name="killed", parameters={"gamma": {"logspace": {"start": 0.2, "stop": 20, "num": 16}}})
    spec["synthesis"]["objective"] = "compliant"  # ~0.2 s per point
    spec_path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    record = out / "killed.points.jsonl"
    exe = Path(sys.executable).parent / "impedance-synth"
    proc = subprocess.Popen([str(exe), "sweep", str(spec_path), "-o", str(out),
                             "--scheduler", cluster.scheduler_address, "-q"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if record.exists() and len(record.read_text().splitlines()) >= 3:
                break
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    done = lines(record)
    assert 3 <= len(done) < 16, "the run must be killed part way"
    deadline = time.monotonic() + 20  # the scheduler drops the dead client's tasks; a running one finishes
    while cluster.scheduler.tasks and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not cluster.scheduler.tasks
    count_solves.clear()
    res = run_sweep(spec_path, out, client=None, scheduler=cluster.scheduler_address, progress=False, plots=False)
    assert res.complete and res.skipped == len(done) and res.computed == 16 - len(done)
    assert len(count_solves) == 16 - len(done)
    assert not {r["params"]["gamma"] for r in done} & set(count_solves)
    keys = [r["key"] for r in lines(record)]
    assert len(keys) == len(set(keys)) == 16
