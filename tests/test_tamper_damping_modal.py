"""Every stored field of a ``method: damping`` or ``method: modal`` result is a claim that ``verify``
checks: a copy of a solved result with any one leaf edited (the tamper corpus of ``tamper.py``) is
rejected (`SpecError`, exit 2) or fails a claim (exit 1), and the untouched result verifies (exit 0).

Problems: Coleman et al. C1 (joint space, K), C8 (inertia-shaped: a cluster of five equal modes),
C10 (the naive design), C11 (a non-quadratic potential), the task-space design of
``damping_reference.TASK_2LINK``, and Saldarriaga et al.'s modal problems (the printed appendix
matrices with a study of C_C(3, 5), and the Panda model at q0)."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from damping_reference import TASK_2LINK
from tamper import caught as caught_by, tampered
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.errors import SpecError
from impedance_synth.methods import damping as spec_damping
from impedance_synth.methods import modal as spec_modal
from impedance_synth.methods.damping.method import damping_mismatches
from impedance_synth.methods.modal.method import modal_mismatches
from paths import PROBLEMS

runner = CliRunner()

#: problem → (module, how to solve it)
CORPUS = {
    "coleman_panda_C1": (spec_damping, lambda: spec_damping.solve_file(PROBLEMS / "coleman_panda_C1.yaml")),
    "coleman_panda_C8": (spec_damping, lambda: spec_damping.solve_file(PROBLEMS / "coleman_panda_C8.yaml")),
    "coleman_panda_C10": (spec_damping, lambda: spec_damping.solve_file(PROBLEMS / "coleman_panda_C10.yaml")),
    "coleman_panda_C11": (spec_damping, lambda: spec_damping.solve_file(PROBLEMS / "coleman_panda_C11.yaml")),
    "two_link_task": (spec_damping, lambda: spec_damping.solve(TASK_2LINK)),
    "saldarriaga_panda_modal": (spec_modal, lambda: spec_modal.solve_file(PROBLEMS / "saldarriaga_panda_modal.yaml")),
    "saldarriaga_panda_circle": (spec_modal,
                                 lambda: spec_modal.solve_file(PROBLEMS / "saldarriaga_panda_circle.yaml")),
}


def as_json(result) -> dict:
    return json.loads(json.dumps(result.to_dict()))


@pytest.fixture(scope="module")
def docs():
    """Each corpus problem solved once for the module (JSON form)."""
    return {name: as_json(solve()) for name, (_, solve) in CORPUS.items()}


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def write(tmp_path, doc, name="result.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def caught(module, doc) -> bool:
    """True if the method's ``verify`` rejects ``doc`` (`tamper.caught`)."""
    return caught_by(module.verify, doc)


# --------------------------------------------------------------------------- the corpus
@pytest.mark.parametrize("problem", list(CORPUS))
def test_untouched_result_verifies(docs, problem):
    module, _ = CORPUS[problem]
    report = module.verify(docs[problem])
    assert report.passed, [str(c) for c in report.claims if not c.holds]
    rerun = next(c for c in report.claims if c.name == "the design's own checks, rerun from the spec")
    assert rerun.holds and "every stored field agrees" in rerun.detail
    assert len(report.claims) > 3                     # the independent claims still run beside it


@pytest.mark.parametrize("problem", list(CORPUS))
def test_every_tampered_copy_is_caught(docs, problem):
    """One leaf edited at a time, everywhere but the spec (the input) and `PROVENANCE`."""
    module, _ = CORPUS[problem]
    doc = docs[problem]
    skip = ("spec",) + module.PROVENANCE
    corpus = list(tampered(doc, skip=skip))
    assert len(corpus) >= 100
    survivors = [path for path, edited in corpus if not caught(module, edited)]
    assert not survivors, f"{len(survivors)} of {len(corpus)} edits pass verify: {survivors}"
    # every top-level field outside skip was edited at least once
    edited_fields = {path.split(".")[0].split("[")[0] for path, _ in corpus}
    assert edited_fields == {k for k in doc if k not in skip and doc[k] not in ({}, [])}
    assert module.verify(doc).passed                 # the untouched document is still fine afterwards


def test_provenance_is_only_timing_and_spec_dir():
    assert spec_damping.PROVENANCE == ("timing", "spec_dir") == spec_modal.PROVENANCE


@pytest.mark.parametrize("problem", ["coleman_panda_C1", "saldarriaga_panda_modal"])
def test_a_field_verify_does_not_produce_is_rejected(docs, problem):
    module, _ = CORPUS[problem]
    doc = copy.deepcopy(docs[problem])
    doc["gains"] = {"k": [1.0, 2.0]}
    with pytest.raises(SpecError, match=r"gains: a field that verify does not produce"):
        module.verify(doc)
    doc = copy.deepcopy(docs[problem])
    doc["modes"][0]["note"] = "fast"
    with pytest.raises(SpecError, match=r"modes\[1\]\.note: a field that verify does not produce"):
        module.verify(doc)
    doc = copy.deepcopy(docs[problem])
    del doc["modes"][0]["omega_n"]
    with pytest.raises(SpecError):
        module.verify(doc)


def test_the_reported_comparison_block_is_checked(docs):
    """The user report: the naive-vs-proposed ``comparison`` block could be edited freely."""
    doc = copy.deepcopy(docs["coleman_panda_C1"])
    doc["comparison"]["max_zeta_error"] = 0.5
    with pytest.raises(SpecError, match=r"comparison\.max_zeta_error: stored 0\.5, recomputed 13\.09"):
        spec_damping.verify(doc)
    doc = copy.deepcopy(docs["coleman_panda_C1"])
    doc["comparison"]["D"][6][6] = 5.0
    with pytest.raises(SpecError, match=r"comparison\.D\[7\]\[7\]: stored 5\.0, recomputed 8\.94"):
        spec_damping.verify(doc)


def test_stored_verification_must_agree(docs):
    doc = copy.deepcopy(docs["saldarriaga_panda_modal"])
    doc["verification"]["claims"][0]["holds"] = False
    doc["verification"]["passed"] = False
    with pytest.raises(SpecError, match=r"verification\.passed: stored False, recomputed True; "
                                        r"verification\.claims\[1\]\.holds"):
        spec_modal.verify(doc)


# --------------------------------------------------------------------------- round-off is not an edit
@pytest.mark.parametrize("problem", ["coleman_panda_C1", "coleman_panda_C8", "saldarriaga_panda_circle"])
def test_round_off_in_the_inputs_is_not_a_disagreement(docs, problem):
    """A recomputation from inputs moved by 1e-15 (relative) agrees in every numeric field: the
    double roots of ξ = 1 (C1), the cluster of five equal modes (C8) and the round-off zeros of
    K_q (circle) have their own tolerances, and so do the claims' values (noise-level errors
    included: see test_claim_values_modes.py)."""
    module, _ = CORPUS[problem]
    doc = docs[problem]
    spec = copy.deepcopy(doc["spec"])
    key = "q_star" if module is spec_damping else "q"
    rng = np.random.default_rng(3)
    spec[key] = (np.asarray(spec[key]) * (1 + 1e-15 * rng.standard_normal(len(spec[key])))).tolist()
    other = as_json(module.solve(spec, Path(doc["spec_dir"])))
    other["spec"] = doc["spec"]
    mismatches = (damping_mismatches if module is spec_damping else modal_mismatches)(doc, other)
    assert [str(m) for m in mismatches] == []


# --------------------------------------------------------------------------- without a spec
def test_a_result_without_its_spec_is_rejected(docs):
    for problem in ("coleman_panda_C11", "saldarriaga_panda_modal"):
        module, _ = CORPUS[problem]
        doc = copy.deepcopy(docs[problem])
        doc["spec"] = None
        with pytest.raises(SpecError, match=r"verify needs the spec the result was made from"):
            module.verify(doc)


def spring_doc(d):
    """A hand-written damping result: m = (2, 0.5), k = (50, 8), ξ = (0.3, 1), damping d."""
    m, k = np.array([2.0, 0.5]), np.array([50.0, 8.0])
    d = np.asarray(d, dtype=float)
    return {"method": "damping", "approach": "proposed", "M": np.diag(m).tolist(), "K": np.diag(k).tolist(),
            "D": np.diag(d).tolist(), "xi": [0.3, 1.0],
            "modes": [{"zeta": float(z), "omega_n": float(w)} for z, w in zip(d / (2 * np.sqrt(k * m)), np.sqrt(k / m))]}


def test_hand_written_results_hold_only_checked_fields():
    good = spring_doc(2 * np.array([0.3, 1.0]) * np.sqrt([100.0, 4.0]))
    assert spec_damping.verify(good).passed
    for extra in ({"comparison": {"max_zeta_error": 0.0}}, {"verification": {"passed": True, "claims": []}},
                  {"spec_dir": "/tmp"}):
        with pytest.raises(SpecError, match=rf"{next(iter(extra))} cannot be checked without one"):
            spec_damping.verify(dict(good, **extra))
    bad = copy.deepcopy(good)
    bad["modes"][0]["kind"] = "underdamped"
    with pytest.raises(SpecError, match=r"modes\[1\]\.kind cannot be checked"):
        spec_damping.verify(bad)


def test_hand_written_modal_result_without_a_mapping(docs):
    doc = {k: docs["saldarriaga_panda_modal"][k] for k in ("method", "M", "K_q", "C_q")}
    doc["modes"] = [{k: m[k] for k in ("kind", "zeta", "omega_n", "eigenvalues")}
                    for m in docs["saldarriaga_panda_modal"]["modes"]]
    assert spec_modal.verify(doc).passed
    with pytest.raises(SpecError, match=r"K_G cannot be checked"):        # no J, K_C, C_C: nothing checks K_G
        spec_modal.verify(dict(doc, K_G=np.zeros((7, 7)).tolist()))
    full = dict(doc, **{k: docs["saldarriaga_panda_modal"][k] for k in ("J", "K_C", "C_C", "study")})
    with pytest.raises(SpecError, match=r"study\.label.*study\.flags"):  # labels and flags: no claim checks them
        spec_modal.verify(full)
    full["study"] = {k: v for k, v in full["study"].items() if k not in ("label", "flags")}
    assert spec_modal.verify(full).passed


# --------------------------------------------------------------------------- the command line
def test_cli_exit_codes(tmp_path, docs):
    doc = docs["coleman_panda_C1"]
    res = run("verify", write(tmp_path, doc, "untouched.json"))
    assert res.exit_code == 0 and "every claim holds" in res.output, res.output
    edited = copy.deepcopy(doc)
    edited["comparison"]["modes"][0]["zeta"] += 1.0
    res = run("verify", write(tmp_path, edited, "comparison.json"))
    assert res.exit_code == 2, res.output
    assert "result disagrees with its spec: comparison.modes[1].zeta: stored" in res.output
    edited = copy.deepcopy(docs["saldarriaga_panda_circle"])
    edited["stable"] = False
    res = run("verify", write(tmp_path, edited, "modal.json"))
    assert res.exit_code == 2 and "stable: stored False, recomputed True" in res.output, res.output
    res = run("verify", write(tmp_path, dict(doc, D="stiff"), "malformed.json"))
    assert res.exit_code == 2 and "D must be a matrix of numbers" in res.output, res.output
    # a failing claim: the naive damping 2ξ√k written by hand as if it met ξ
    res = run("verify", write(tmp_path, spring_doc(2 * np.array([0.3, 1.0]) * np.sqrt([50.0, 8.0])), "naive.json"))
    assert res.exit_code == 1 and "a claim does not hold" in res.output, res.output
    res = run("verify", write(tmp_path, docs["saldarriaga_panda_modal"], "modal_untouched.json"))
    assert res.exit_code == 0, res.output


# --------------------------------------------------------------------------- every shipped problem
def shipped(method: str) -> list[str]:
    import yaml

    return sorted(p.stem for p in PROBLEMS.glob("*.yaml") if yaml.safe_load(p.read_text()).get("method") == method)


def test_shipped_problems_are_listed():
    assert shipped("damping") == sorted(f"coleman_panda_C{i}" for i in range(1, 12))
    assert shipped("modal") == ["saldarriaga_panda_circle", "saldarriaga_panda_circle_nullspace", "saldarriaga_panda_modal"]


@pytest.mark.parametrize("problem", shipped("damping") + shipped("modal"))
def test_every_shipped_problem_verifies(problem):
    module = spec_damping if problem.startswith("coleman") else spec_modal
    doc = as_json(module.solve_file(PROBLEMS / f"{problem}.yaml"))
    report = module.verify(doc)
    assert report.passed, [str(c) for c in report.claims if not c.holds]
