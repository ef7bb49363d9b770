"""``method: damping`` and ``method: modal`` specs: the problems of Coleman et al. (Table 1) and
Saldarriaga et al. (§5.2), result contracts, the CLI (exit codes, field-naming errors, no partial files)."""

import copy
import json

import numpy as np
import pytest
import scipy.linalg
import yaml
from scipy.optimize import linear_sum_assignment
from damping_reference import TASK_2LINK, first_order
from typer.testing import CliRunner

from impedance_synth.cli.app import app
from impedance_synth.core.errors import SingularPoseError, SpecError
from impedance_synth.robots import planar_2link
from impedance_synth.methods import damping as spec_damping
from impedance_synth.methods import modal as spec_modal
from impedance_synth.methods.registry import METHODS, method_module
from paths import PROBLEMS

CASES = [f"C{i}" for i in range(1, 12)]
runner = CliRunner()

#: Coleman et al. §3.1 and Table 1.
K_D = np.diag([80.0, 40, 80, 40, 80, 80, 20])
K_N = np.array([[80.0, 0, 0, 0, 0, 0, 0], [0, 184, 0, -72, 0, 0, 0], [0, 0, 80, 0, 0, 0, 0],
                [0, -72, 0, 76, 0, 0, 0], [0, 0, 0, 0, 80, 0, 0], [0, 0, 0, 0, 0, 80, 0],
                [0, 0, 0, 0, 0, 0, 20]])
TABLE_1 = {  # case: (q*, ξ, K)
    "C1": (1 / 4, 1, K_D), "C2": (1 / 4, np.sqrt(2) / 2, K_D), "C3": (1 / 4, 1.5, K_N),
    "C4": (1 / 4, [0.5, 0.7, 0.7, 1, 1.3, 1.3, 1.5], K_D), "C5": (1 / 4, 1, K_N), "C6": (1 / 2, 1, K_D),
    "C7": (1 / 10, 1, K_D), "C8": (1 / 4, 1, None), "C9": (1 / 4, 1, K_D / 4), "C10": (1 / 4, 1, K_D / 4),
    "C11": (1 / 4, 1, K_D),
}


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def results():
    return {c: spec_damping.solve_file(PROBLEMS / f"coleman_panda_{c}.yaml") for c in CASES}


@pytest.fixture(scope="module")
def modal_result():
    return spec_modal.solve_file(PROBLEMS / "saldarriaga_panda_modal.yaml")


def test_methods_registered():
    assert METHODS["damping"] == "impedance_synth.methods.damping" and METHODS["modal"] == "impedance_synth.methods.modal"
    assert method_module("damping") is spec_damping and method_module("modal") is spec_modal


@pytest.mark.parametrize("case", CASES)
def test_table_1_cases(results, case):
    """Each case's q*, ξ and K as Table 1 gives them; the closed loop checked independently."""
    r = results[case]
    q, xi, K = TABLE_1[case]
    np.testing.assert_allclose(r.poses[0]["q"], np.full(7, q), rtol=1e-15)
    np.testing.assert_allclose(r.xi, np.broadcast_to(xi, (7,)), rtol=1e-15)
    if K is not None:
        np.testing.assert_allclose(r.K, K, rtol=1e-14)
    assert r.passed, [c.to_dict() for c in r.claims if not c.holds]
    lin = next(c for c in r.claims if c.name == "linearisation")
    assert lin.holds and "ABA" in lin.detail
    if case != "C10":
        modes = r.to_dict()["modes"]
        # mode by mode; C8 repeats σ_K = 2500 for five modes (a defective cluster, roots known to √ε)
        tol = 1e-4 if case == "C8" else 1e-7
        np.testing.assert_allclose([m["zeta"] for m in modes], r.xi, atol=tol)


def test_c1_and_c11_have_the_same_linearisation(results):
    """§3.1: "the linearized systems obtained from C1 and C11 are the same"."""
    c1, c11 = results["C1"], results["C11"]
    assert c11.stiffness_source == "potential" and c1.stiffness_source == "K"
    np.testing.assert_allclose(c11.K, c1.K, rtol=1e-15)
    np.testing.assert_allclose(c11.D, c1.D, rtol=1e-13)
    A1, A11 = c1.linearisation["A"], c11.linearisation["A"]
    assert np.max(np.abs(A1 - A11)) <= 1e-6 * np.max(np.abs(A1))   # two separate finite-difference runs


def test_c10_is_the_naive_design_and_misses_xi(results):
    """C10: D = 2ξK^½ with K = K_d/4 (eq. 19), which ignores M and so misses ξ = 1; C9 (proposed) meets it."""
    c9, c10 = results["C9"], results["C10"]
    np.testing.assert_allclose(c10.D, np.diag(2 * np.sqrt(np.diag(K_D) / 4)), rtol=1e-15)
    zeta10 = np.array([m["zeta"] for m in c10.to_dict()["modes"]])
    assert np.max(np.abs(zeta10 - 1)) > 0.5
    np.testing.assert_allclose(c10.comparison["D"], c9.D, rtol=1e-12)
    # C9's comparison block is the naive design of C10, from (M, K, D) instead of the robot's dynamics
    assert c9.comparison["max_zeta_error"] == pytest.approx(np.max(np.abs(zeta10 - 1)), rel=1e-6)


def test_c8_stiffness_is_inertia_shaped(results):
    """K_m = 1000 φ_m⁻¹ diag(2.5, 2.5, 2.5, 2.5, 3.6, 2.5, 10) φ_m⁻ᵀ (§3.1), φ_m recomputed here."""
    r = results["C8"]
    phi = np.linalg.cholesky(np.linalg.inv(r.M)).T
    K_m = 1000 * np.linalg.inv(phi) @ np.diag([2.5, 2.5, 2.5, 2.5, 3.6, 2.5, 10]) @ np.linalg.inv(phi).T
    np.testing.assert_allclose(r.K, K_m, rtol=1e-9)
    np.testing.assert_allclose(sorted(m["omega_n"] for m in r.to_dict()["modes"]),
                               sorted(np.sqrt(1000 * np.array([2.5, 2.5, 2.5, 2.5, 3.6, 2.5, 10]))), rtol=1e-5)


def test_c4_ratios_go_to_modes_by_decreasing_frequency(results):
    r = results["C4"]
    modes = r.to_dict()["modes"]
    w = [m["omega_n"] for m in modes]
    assert w == sorted(w, reverse=True)
    np.testing.assert_allclose([m["zeta"] for m in modes], [0.5, 0.7, 0.7, 1, 1.3, 1.3, 1.5], atol=1e-7)


def test_damping_contract_keys(results):
    doc = json.loads(json.dumps(results["C2"].to_dict()))
    assert doc["method"] == "damping" and doc["name"] == "coleman_panda_C2"
    for key in ("M", "K", "D"):
        assert np.array(doc[key]).shape == (7, 7)
    assert len(doc["xi"]) == 7 and len(doc["modes"]) == 7
    assert all({"zeta", "omega_n"} <= set(m) for m in doc["modes"])
    np.testing.assert_allclose([m["zeta"] for m in doc["modes"]], np.sqrt(2) / 2, atol=1e-7)
    assert doc["verification"]["passed"] is True
    assert doc["poses"] == [{"q": [0.25] * 7}] and "q_star" not in doc       # one field name for the pose


def test_results_share_the_base_and_report_claims(results, modal_result):
    """Both results are `methods.base.Result`s: passed from their claims, a `Report`, the method name."""
    from impedance_synth.core.claims import Report
    from impedance_synth.methods.base import Result

    for r, method in ((results["C1"], "damping"), (modal_result, "modal")):
        assert isinstance(r, Result) and r.method == method == r.to_dict()["method"]
        assert isinstance(r.report, Report) and r.report.passed is r.passed is True
        assert r.to_dict()["verification"] == r.report.to_dict()
    assert isinstance(spec_damping.verify(json.loads(json.dumps(results["C1"].to_dict()))), Report)


@pytest.mark.parametrize("module, problem", [("damping", "coleman_panda_C1"), ("modal", "saldarriaga_panda_modal")])
def test_solve_file_rejects_an_option_it_does_not_take(module, problem):
    module = spec_damping if module == "damping" else spec_modal
    with pytest.raises(SpecError, match=r"solve_file of method .(damping|modal).: unknown option\(s\) solver; it takes no option"):
        module.solve_file(PROBLEMS / f"{problem}.yaml", solver="MOSEK")


def test_explicit_inertia_spec():
    """An explicit M and a full K: D from Prop. 1, ζ = ξ (two modes, one ratio each)."""
    spec = {"name": "two", "method": "damping", "M": [[2.0, 0.3], [0.3, 1.0]], "K": [[50, 5], [5, 20]],
            "xi": [0.3, "sqrt(2)/2"]}
    r = spec_damping.solve(spec)
    assert r.passed and r.robot is None
    np.testing.assert_allclose([m["zeta"] for m in r.modes()], [0.3, np.sqrt(2) / 2], atol=1e-12)


def test_modal_contract_keys_and_table(modal_result):
    r = modal_result
    doc = json.loads(json.dumps(r.to_dict()))
    assert doc["method"] == "modal" and r.passed
    assert np.array(doc["K_q"]).shape == (7, 7) and np.array(doc["C_q"]).shape == (7, 7)
    kinds = [m["kind"] for m in doc["modes"]]
    assert kinds.count("underdamped") == 4 and kinds.count("overdamped") == 2 and kinds.count("zero") == 1
    assert all({"zeta", "omega_n", "kind", "eigenvalues"} <= set(m) for m in doc["modes"])
    under = sorted((m["omega_n"], m["zeta"]) for m in doc["modes"] if m["kind"] == "underdamped")
    # §5.2: (15.0, 0.20), (31.8, 0.26), (49.1, 0.089 printed; 0.0910 from the printed matrices), (179, 0.68)
    assert np.all(np.abs(np.array([w for w, _ in under]) - [15.0, 31.8, 49.1, 179]) < [0.1, 0.1, 0.1, 1])
    assert np.all(np.abs(np.array([z for _, z in under]) - [0.20, 0.26, 0.0910, 0.68]) < [0.01, 0.01, 0.001, 0.01])
    st = doc["study"]
    assert st["element"] == [[3, 5]] and st["matrix"] == "C_C" and len(st["values"]) == 81
    assert np.array(st["zeta"], dtype=float).shape == (7, 81)
    assert any("positive definiteness" in f for f in st["flags"])
    assert doc["poses"] == [] and "q" not in doc                         # explicit M and J: no pose


def test_modal_spec_with_a_robot_wrench_and_velocity():
    """Robot, pose and frame; a wrench (K_G) and a joint velocity (K_B) make K_q non-symmetric."""
    spec = {"name": "panda_kb", "method": "modal", "robot": "panda", "frame": "panda_hand_tcp",
            "q": [0, "-pi/4", 0, "-3*pi/4", 0, "pi/2", "pi/4"], "qd": [0.1, -0.2, 0.1, 0.3, 0, 0.1, 0],
            "wrench": [0, 0, -10, 0, 0, 0],
            "K_C": [3000, 5000, 12000, 100, 150, 100], "C_C": [20, 30, 40, 12, 22, 0.75],
            "study": {"element": ["z", "ry"], "values": [0, 20, 40]}}
    r = spec_modal.solve(spec)
    assert np.any(r.impedance.K_B) and np.any(r.impedance.K_G)
    assert not np.allclose(r.impedance.K_q, r.impedance.K_q.T)
    assert r.study_elements == [(2, 4)] and r.passed
    assert next(c for c in r.claims if c.name == "mapping round trip").holds


# --------------------------------------------------------------------------- task space (Remark 2)
def decoupled_roots(M, K, xi):
    """Roots ω_i(-ξ_i ± √(ξ_i² - 1)) with ω_i² the generalised eigenvalues of (K, M) (scipy), highest first."""
    w = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[::-1])
    xi = np.asarray(xi, dtype=float)
    d = np.sqrt((xi**2 - 1).astype(complex))
    return np.concatenate([w * (-xi + d), w * (-xi - d)])


def multiset_error(a, b):
    """Largest distance of a one-to-one matching of a to a subset of b, relative to max |b|."""
    cost = np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :])
    r, c = linear_sum_assignment(cost)
    return float(np.max(cost[r, c])) / max(1.0, float(np.max(np.abs(b)))), np.delete(np.asarray(b), c)


def test_task_space_design_on_a_square_jacobian():
    """Planar arm, end-effector x-y (J square): Λ = J⁻ᵀ M J⁻¹; the task loop (Λ, K_x, D_x) has ζ = ξ, and the
    joint loop with Jᵀ D_x J, linearised from the forward dynamics, has the task design's eigenvalues."""
    r = spec_damping.solve(TASK_2LINK)
    assert r.passed and r.space == "task"
    robot = planar_2link()
    q = np.array([0.3, 1.2])
    M_q, J = robot.mass_matrix(q), robot.frame_jacobian(q, "ee")[:2]
    Jinv = np.linalg.inv(J)
    np.testing.assert_allclose(r.M, Jinv.T @ M_q @ Jinv, rtol=1e-12)
    K_x, xi = np.array([[400.0, 50], [50, 900]]), np.array([0.4, 1.7])
    np.testing.assert_allclose(r.K, K_x, rtol=1e-15)
    ref = decoupled_roots(r.M, K_x, xi)
    err, _ = multiset_error(np.linalg.eigvals(first_order(r.M, K_x, r.D)), ref)
    assert err <= 1e-10
    np.testing.assert_allclose(r.task["D_q"], J.T @ r.D @ J, rtol=1e-12)
    np.testing.assert_allclose(r.task["K_q"], J.T @ K_x @ J, rtol=1e-12)
    err, rest = multiset_error(np.linalg.eigvals(r.linearisation["A"]), ref)   # ABA, central differences
    assert err <= 1e-8 and rest.size == 0
    np.testing.assert_allclose([m["zeta"] for m in r.modes()], xi, atol=1e-8)


def test_task_space_design_on_a_redundant_arm():
    """Panda, position of panda_hand_tcp (3×7): three designed modes and 7 - 3 zero modes in the joint loop."""
    spec = {"name": "panda_position", "method": "damping", "robot": "panda",
            "q_star": [0, "-pi/4", 0, "-3*pi/4", 0, "pi/2", "pi/4"], "space": "task",
            "task": [{"type": "frame_position", "frame": "panda_hand_tcp"}], "K": [3000, 5000, 12000],
            "xi": [0.7, 0.5, 1.3]}
    r = spec_damping.solve(spec)
    assert r.passed and r.task["n_zero_modes"] == 4
    M_q, J = r.task["M_q"], r.task["J"]
    np.testing.assert_allclose(r.M, np.linalg.inv(J @ np.linalg.solve(M_q, J.T)), rtol=1e-10)
    err, rest = multiset_error(decoupled_roots(r.M, r.K, [0.7, 0.5, 1.3]), np.linalg.eigvals(r.linearisation["A"]))
    assert err <= 1e-7 and np.max(np.abs(rest)) < 1e-3     # 8 roots at 0: null-space motion, undamped
    np.testing.assert_allclose([m["zeta"] for m in r.modes()], [0.7, 0.5, 1.3], atol=1e-7)


def test_task_space_spec_errors(tmp_path):
    with pytest.raises(SpecError, match=r"task: unknown frame 'hand'"):
        spec_damping.solve(dict(TASK_2LINK, task=[{"type": "frame_position", "frame": "hand"}]))
    with pytest.raises(SpecError, match=r"space: task with a robot needs task"):
        spec_damping.solve({k: v for k, v in TASK_2LINK.items() if k != "task"})
    with pytest.raises(SingularPoseError, match=r"task: the task Jacobian is singular at q\* = \[0.3, 0\] rad"):
        spec_damping.solve(dict(TASK_2LINK, q_star=[0.3, 0.0]))           # stretched arm
    spec = tmp_path / "singular.yaml"
    spec.write_text(yaml.safe_dump(dict(TASK_2LINK, q_star=[0.3, 0.0])))
    res = run("solve", spec, "-o", tmp_path / "out")
    assert res.exit_code == 2 and "singular" in res.output


def test_damping_result_plot(results):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = results["C2"]
    ax = r.plot()
    closed = next(line for line in ax.get_lines() if line.get_label().startswith("proposed"))
    lam = np.array([complex(*e) for m in r.modes() for e in m["eigenvalues"]])
    np.testing.assert_allclose(closed.get_xdata(), lam.real)
    np.testing.assert_allclose(closed.get_ydata(), lam.imag)
    ray = next(line for line in ax.get_lines() if line.get_label() == "ζ = ξ")
    x, y = ray.get_xdata()[1], ray.get_ydata()[1]
    assert -x / np.hypot(x, y) == pytest.approx(np.sqrt(2) / 2, rel=1e-12)     # the ray of ζ = ξ = √2/2
    plt.close("all")


# --------------------------------------------------------------------------- bad specs
BASE_DAMPING = {"name": "t", "method": "damping", "M": [[1.0, 0.0], [0.0, 2.0]], "K": [10, 20], "xi": 1}
BASE_MODAL = yaml.safe_load((PROBLEMS / "saldarriaga_panda_modal.yaml").read_text())


def with_(base, **changes):
    d = copy.deepcopy(base)
    for k, v in changes.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return d


@pytest.mark.parametrize("changes, match", [
    ({"xi": -1}, r"xi: damping ratios must be positive"),
    ({"xi": [1, 0]}, r"xi: damping ratios must be positive"),
    ({"xi": [1, 1, 1]}, r"xi: expected one damping ratio or 2"),
    ({"xi": "pi/"}, r"xi: .*cannot parse"),
    ({"M": [[1.0, 0.0], [0.0, -2.0]]}, r"M: M must be positive definite"),
    ({"M": [[1.0, 0.5], [0.0, 2.0]]}, r"M: M must be symmetric"),
    ({"K": [10, -20]}, r"K: K must be positive definite"),
    ({"K": [10, 20, 30]}, r"K: expected a diagonal of 2 numbers"),
    ({"K": [[1, 2], [3, 4]]}, r"K: K must be symmetric"),
    ({"approach": "fast"}, r"approach"),
    ({"colour": "red"}, r"colour: unknown field"),
    ({"xi": None}, r"xi: missing field"),
    ({"robot": "panda"}, r"either robot .* or an explicit inertia M"),
    ({"M": None}, r"either robot .* or an explicit inertia M"),
    ({"approach": "inertia_shaped"}, r"inertia_shaped goes with sigma_K"),
    ({"potential": {"terms": [{"type": "log_cosh", "alpha": [1, 1]}]}}, r"exactly one of K, potential or sigma_K"),
    ({"space": "task"}, r"space: task with an explicit M needs J"),
    ({"J": [[1, 0]]}, r"J apply only to space: task"),
    ({"space": "plane", "J": [[1, 0]]}, r"space: .*'joint' or 'task'"),
    ({"space": "task", "J": [[1, 0, 0]]}, r"J: expected m×2 \(one column per joint of M\), got shape \(1, 3\)"),
    ({"space": "task", "J": [[1, 0]], "xi": [1, 1]}, r"xi: expected one damping ratio or 1 \(one per task mode\)"),
    ({"space": "task", "J": [[1, 0]], "K": [1, 2]}, r"K: expected a diagonal of 1 numbers"),
])
def test_bad_damping_specs_name_the_field(changes, match):
    with pytest.raises(SpecError, match=match):
        spec_damping.solve(with_(BASE_DAMPING, **changes))


def test_bad_potentials_name_the_term():
    base = with_(BASE_DAMPING, K=None)
    with pytest.raises(SpecError, match=r"potential.terms\[1\].joint: joint number 3 out of range"):
        spec_damping.solve(with_(base, potential={"terms": [{"type": "power", "joint": 3, "coefficient": 1}]}))
    with pytest.raises(SpecError, match=r"potential.terms\[1\].alpha: expected one number or 2"):
        spec_damping.solve(with_(base, potential={"terms": [{"type": "log_cosh", "alpha": [1, 1, 1]}]}))
    with pytest.raises(SpecError, match=r"potential: Hessian of V_d at q\* must be positive definite.*\(Assumption 2\)"):
        spec_damping.solve(with_(base, potential={"terms": [{"type": "power", "joint": 1, "coefficient": 1}]}))
    with pytest.raises(SpecError, match=r"potential.terms\[1\]: .*cubic.*expected tags"):
        spec_damping.solve(with_(base, potential={"terms": [{"type": "cubic"}]}))


@pytest.mark.parametrize("changes, match", [
    ({"K_C": [1, 2, 3]}, r"K_C: expected a diagonal of 6 numbers"),
    ({"C_C": [[1, 2], [3, 4]]}, r"C_C: expected an 6×6 matrix"),
    ({"M": [[1.0, 0.0], [0.0, 1.0]]}, r"J: expected m×2"),
    ({"J": None}, r"give robot .*or both M and J"),
    ({"wrench": [0, 0, 1, 0, 0, 0]}, r"wrench: K_G needs"),
    ({"qd": [0] * 7}, r"qd: K_B needs"),
    ({"study": {"element": [3, 7], "values": [0, 1]}}, r"study.element: index 7 out of range, expected 1..6"),
    ({"study": {"element": ["z", "roll"], "values": [0, 1]}}, r"study.element: unknown axis 'roll'"),
    ({"study": {"element": [3, 5], "values": []}}, r"study.values"),
    ({"study": {"element": [3, 5], "values": {"start": 0, "stop": 1, "num": 1}}}, r"study.values.*num"),
    ({"mapping": "classical", "J_dot": [[0] * 7] * 6}, r"mapping: classical is JᵀK_C J only"),
    ({"zero_tol": -1}, r"zero_tol"),
])
def test_bad_modal_specs_name_the_field(changes, match):
    with pytest.raises(SpecError, match=match):
        spec_modal.solve(with_(BASE_MODAL, **changes))


def test_modal_robot_fields_checked():
    spec = {"name": "x", "method": "modal", "robot": "panda", "q": [0] * 7, "K_C": 100, "C_C": 10}
    with pytest.raises(SpecError, match="robot needs frame"):
        spec_modal.solve(spec)
    with pytest.raises(SpecError, match="frame: unknown frame 'hand'"):
        spec_modal.solve(dict(spec, frame="hand"))
    with pytest.raises(SpecError, match="q: expected 7 joint values"):
        spec_modal.solve(dict(spec, frame="panda_hand_tcp", q=[0, 0]))


# --------------------------------------------------------------------------- CLI
@pytest.mark.parametrize("problem, method", [("coleman_panda_C11", "damping"), ("coleman_panda_C10", "damping"),
                                             ("saldarriaga_panda_modal", "modal")])
def test_cli_solve_writes_the_result(tmp_path, problem, method):
    res = run("solve", PROBLEMS / f"{problem}.yaml", "-o", tmp_path)
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / f"{problem}.json").read_text())
    assert doc["method"] == method and doc["name"] == problem
    keys = {"M", "K", "D", "xi", "modes"} if method == "damping" else {"K_q", "C_q", "modes", "study"}
    assert keys <= set(doc)
    assert "every claim holds" in res.output
    assert ("ζ closed loop" if method == "damping" else "ZP") in res.output


@pytest.mark.parametrize("text, field", [
    ("name: bad\nmethod: damping\nM: [[1, 0], [0, 1]]\nK: [1, 1]\nxi: -0.5\n", "xi"),
    ("name: bad\nmethod: damping\nM: [[1, 0], [0, -1]]\nK: [1, 1]\nxi: 1\n", "M"),
    ("name: bad\nmethod: damping\nM: [[1, 0], [0, 1]]\nK: [1, 1, 1]\nxi: 1\n", "K"),
    ("name: bad\nmethod: modal\nM: [[1, 0], [0, 1]]\nJ: [[1, 0], [0, 1]]\nK_C: [1, 1]\nC_C: [1, 1]\n"
     + "study: {element: [1, 3], values: [0, 1]}\n", "study.element"),
    ("name: bad\nmethod: modal\nM: [[1, 0], [0, 1]]\nJ: [[1, 0], [0, 1]]\nK_C: [1, 1]\nC_C: [1, 1]\nspeed: 3\n",
     "speed"),
])
def test_cli_bad_spec_exits_2_names_the_field_and_writes_nothing(tmp_path, text, field):
    spec = tmp_path / "bad.yaml"
    spec.write_text(text)
    out = tmp_path / "out"
    res = run("solve", spec, "-o", out)
    assert res.exit_code == 2, res.output
    assert f"{field}:" in res.output
    assert not out.exists() or not any(out.iterdir())
