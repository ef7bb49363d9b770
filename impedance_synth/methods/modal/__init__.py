"""``method: modal``: Cartesian → joint impedance, modal analysis and parameter studies (Saldarriaga et al.).

A spec reads::

    name: saldarriaga_panda_modal
    method: modal
    M: [[...], ...]               # joint inertia at the pose, kg·m² (n×n), and
    J: [[...], ...]               # the Jacobian (m×n, rows x, y, z, rx, ry, rz), for a user's own
                                  # identified model; or instead: robot, q (rad) and frame
    K_C: [3000, 5000, 12000, 100, 150, 100]   # a diagonal or a full m×m matrix
    C_C: [20, 30, 40, 12, 22, 0.75]
    wrench: [0, 0, -10, 0, 0, 0]  # optional f (N, N·m) → K_G (17); needs a robot (or give K_G)
    qd: [...]                     # optional q̇ (rad/s) → K_B = JᵀC_C J̇; needs a robot (or give J_dot)
    mapping: complete             # complete (18) | classical (JᵀK_C J only)
    nullspace:                    # optional, a redundant arm (J of m < n rows): the self-motion's
      stiffness: 20               # K_n, N·m/rad (a number × I, a diagonal or n×n), and
      damping: 3.5                # D_n, N·m·s/rad: K_q += NᵀK_n N, C_q += NᵀD_n N, N = I − J̄J with the
                                  # dynamically consistent J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹; no ZP mode is left
    study:                        # optional parameter study (Fig. 7)
      matrix: C_C                 # C_C | K_C
      element: [3, 5]             # (row, col) from 1, or axis names [z, ry]; or a list of elements
      values: {start: 0, stop: 100, num: 101}   # or a list of numbers

Matrix elements are numbered from 1, as in the papers, or named by the
Cartesian axes of J's rows: x, y, z (translation), rx, ry, rz (rotation), for
m = 6.  Several elements in ``element`` all take the same value (e.g.
``[[3, 5], [5, 3]]`` for a symmetric change).  Every number may be an
expression (``pi/4``).

The result holds K_q, C_q (and K_J, K_G, K_B), the modes of
A = [[0, I], [-M⁻¹K_q, -M⁻¹C_q]] (eq. 23) with ζ, ω_n and kind, the ZP modes
set apart, and the study: ζ and ω_n per mode per value, flags where a mode
crosses into the right half plane or the varied matrix loses positive
definiteness.

Result JSON: the keys ``method`` ("modal"), ``K_q``, ``C_q``, ``modes`` (each
``zeta`` (None for a zero mode), ``omega_n`` in rad/s, ``kind`` ∈ {underdamped,
overdamped, zero}, ``eigenvalues`` as [re, im] pairs in 1/s, ``stable``) and
``study`` (``matrix``, ``element`` as a list of 1-based [row, col] pairs,
``values``, ``zeta`` and ``omega_n`` per mode per value, ``kind``, ``stable``
and ``positive_definite`` per value, ``flags``; None without a study) are a
contract.  Also: ``K_J``, ``K_G``, ``K_B``, ``M``, ``J``, ``J_dot`` (None
without a joint velocity), ``K_C``, ``C_C``, ``n_zero_modes``, ``pairing``,
``robot``, ``poses`` (``[{"q": q}]`` in rad with a robot, empty with explicit
matrices), ``frame``, ``verification``, the validated ``spec`` and ``spec_dir``; with a
``nullspace``, the field ``nullspace`` (``projector`` = "dynamically_consistent", ``K_n``,
``D_n``, and ``K_N`` = NᵀK_n N, ``C_N`` = NᵀD_n N, both included in K_q and C_q).

`verify` recomputes the whole document from its stored spec and compares every
field (but `PROVENANCE`), and re-checks the stored matrices, modes and study
without the modal analysis code (`independent_checks`): see its notes.  `ModalResult.plot` and
`ModalStudy.plot` draw the study (`impedance_synth.plotting.modal`).

The modules: `schema` (the spec), `model` (M, J, J̇, K_G at the pose; the study's
elements), `result` (`ModalResult`), `method` (`solve`, `solve_file`, `verify`),
`checks` (`independent_checks`), `tolerances` and `report` (`print_result`).
"""

from impedance_synth.methods.common import PROVENANCE, RangeSpec, matrix_of
from impedance_synth.methods.modal.checks import independent_checks
from impedance_synth.methods.modal.method import solve, solve_file, verify
from impedance_synth.methods.modal.model import AXIS_NAMES, build_system
from impedance_synth.methods.modal.report import print_result
from impedance_synth.methods.modal.result import ModalResult
from impedance_synth.methods.modal.schema import ModalSpec, StudySpec, load_spec, parse_spec

__all__ = ["ModalSpec", "StudySpec", "RangeSpec", "ModalResult", "AXIS_NAMES", "parse_spec", "load_spec",
           "build_system", "matrix_of", "solve", "solve_file", "verify", "independent_checks", "PROVENANCE",
           "print_result"]
