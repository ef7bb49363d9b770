"""Operation-space linearisation at many poses at once (Larby & Forni §IV-A, eqs (6)–(7)).

`linearize_batch` computes the same plants as `impedance_synth.opspace.linearize`
pose by pose, but with the linear algebra stacked over the poses:

* **per pose, in Pinocchio** — M(q) (CRBA), J_c(q), J_d(q), h_c(q), h_d(q): the
  kinematics and dynamics algorithms have no batched form, and each call is a few
  microseconds of C++.  The task maps are called exactly as `linearize` calls them,
  so these inputs are bit for bit the same.
* **batched, in numpy** — the condition numbers of J_c (stacked SVD), the solves
  M⁻¹J_cᵀ and J_c⁻ᵀJ_dᵀ, the inverse Λ = (J_c M⁻¹ J_cᵀ)⁻¹ and the assembly of
  B1, B2, C, each one call on arrays of shape (P, ·, ·) instead of P Python round
  trips.  numpy's stacked ``solve``, ``inv`` and ``matmul`` call the same LAPACK and
  BLAS kernels on every slice as on a single matrix, so the results agree with
  `linearize` to round-off (the tests hold them to 1e-12 relative).

A singular pose does not stop the batch: it is marked in ``singular`` (with its
condition number) and its plant entries are NaN, so that a workspace certification
can report it rather than drop it.  So is a pose where a task map is not defined
(a `impedance_synth.opspace.maps.FrameOrientation` rotated near π from its
reference, where the log map is discontinuous): its condition number is inf, its
h and J are NaN, and ``notes`` holds the map's message.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from impedance_synth.core.errors import DimensionError, InputError, SingularPoseError
from impedance_synth.opspace.linearize import DEFAULT_MAX_CONDITION, OpSpacePlant, check_inertia, weight_matrix
from impedance_synth.opspace.maps import TaskMap

__all__ = ["PlantBatch", "linearize_batch"]


@dataclass(frozen=True)
class PlantBatch:
    """The plant (7) at P poses, as stacked arrays.

    Attributes
    ----------
    q : ndarray, shape (P, n)
        The poses, rad.
    A : ndarray, shape (2N, 2N)
        ``[[0, I], [0, 0]]``, the same at every pose.
    B1 : ndarray, shape (P, 2N, N)
        ``[0; Λ⁻¹]`` per pose.
    B2 : ndarray, shape (P, 2N, m)
        ``[0; Λ⁻¹ J_c⁻ᵀ J_dᵀ]`` per pose.
    C : ndarray, shape (P, 2m, 2N)
        ``blkdiag(W1 J_d J_c⁻¹, W2 J_d J_c⁻¹)`` per pose.
    Lambda : ndarray, shape (P, N, N)
        Operation-space inertia Λ(q).
    M : ndarray, shape (P, n, n)
        Joint-space inertia M(q), kg·m².
    Jc, Jd : ndarray, shapes (P, N, n), (P, m, n)
        Jacobians of h_c and h_d.
    z_c, z_d : ndarray, shapes (P, N), (P, m)
        h_c(q) and h_d(q).
    cond_Jc : ndarray, shape (P,)
        2-norm condition number of J_c(q) (inf when exactly singular).
    singular : ndarray of bool, shape (P,)
        ``cond_Jc`` above the limit (or not finite): B1, B2, C, Λ are NaN there.
    labels : list of str
        One per pose.
    max_condition : float
        The limit that defined ``singular``.
    notes : list of str
        One per pose: why a task map could not be evaluated there (then ``singular``,
        ``cond_Jc`` inf), else "".
    """

    q: np.ndarray
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C: np.ndarray
    Lambda: np.ndarray
    M: np.ndarray
    Jc: np.ndarray
    Jd: np.ndarray
    z_c: np.ndarray
    z_d: np.ndarray
    cond_Jc: np.ndarray
    singular: np.ndarray
    labels: list[str]
    max_condition: float
    notes: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return self.q.shape[0]

    @property
    def n(self) -> int:
        """Operation-space dimension N."""
        return self.A.shape[0] // 2

    def closed_loop_A(self, K) -> np.ndarray:
        """``A − B1 K`` at every pose, shape (P, 2N, 2N) (NaN at singular poses).

        Parameters
        ----------
        K : array_like, shape (N, 2N)
            State feedback ``[K1 K2]`` (for the spring–damper controller ``[diag(k) diag(b)]``).
        """
        K = np.asarray(K, dtype=float)
        N = self.n
        if K.shape != (N, 2 * N):
            raise DimensionError(f"Incompatible dimensions of K: expected {(N, 2 * N)}, got {K.shape}")
        return self.A[None, :, :] - self.B1 @ K

    def plant(self, i: int) -> OpSpacePlant:
        """The `OpSpacePlant` of pose ``i`` (0-based); `SingularPoseError` at a singular pose."""
        if self.singular[i] and self.notes and self.notes[i]:
            raise SingularPoseError(f"pose {i + 1}: {self.notes[i]}", pose_index=i, q=self.q[i].copy(),
                                    condition_number=float("inf"))
        if self.singular[i]:
            raise SingularPoseError(
                f"pose {i + 1} q = {np.round(self.q[i], 6).tolist()}: J_c is singular or nearly so "
                f"(condition number {self.cond_Jc[i]:.3g} > {self.max_condition:.3g})",
                pose_index=i, q=self.q[i].copy(), condition_number=float(self.cond_Jc[i]),
            )
        return OpSpacePlant(
            A=self.A.copy(), B1=self.B1[i].copy(), B2=self.B2[i].copy(), C=self.C[i].copy(),
            label=self.labels[i], q=self.q[i].copy(), Lambda=self.Lambda[i].copy(), M=self.M[i].copy(),
            Jc=self.Jc[i].copy(), Jd=self.Jd[i].copy(), z_c=self.z_c[i].copy(), z_d=self.z_d[i].copy(),
            cond_Jc=float(self.cond_Jc[i]),
        )


def _poses_array(poses, n: int) -> np.ndarray:
    try:
        Qs = np.asarray(poses, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputError(f"poses must be an array of joint vectors, got {poses!r}") from e
    if Qs.ndim == 1 and Qs.shape[0] == n:
        Qs = Qs[None, :]
    if Qs.ndim != 2 or Qs.shape[1] != n:
        raise DimensionError(f"Incompatible dimensions of poses: expected (P, {n}), got {Qs.shape}")
    if not np.all(np.isfinite(Qs)):
        bad = int(np.argmax(~np.all(np.isfinite(Qs), axis=1)))
        raise InputError(f"poses must hold finite numbers; pose {bad + 1} is {Qs[bad].tolist()}")
    return Qs


def linearize_batch(
    h_c: TaskMap,
    h_d: TaskMap,
    poses: Sequence | np.ndarray,
    W1,
    W2,
    *,
    labels: Sequence[str] | None = None,
    max_condition: float = DEFAULT_MAX_CONDITION,
) -> PlantBatch:
    """Linearise in the operation space of ``h_c`` at every pose of ``poses`` (eq. (7)).

    The numbers are those of `impedance_synth.opspace.linearize` at each pose (to
    round-off); see the module notes for what is batched.

    Parameters
    ----------
    h_c : TaskMap
        Control map z_c = h_c(q), N coordinates; N must equal the robot's n.
    h_d : TaskMap
        Disturbance map z_d = h_d(q), m coordinates (may be ``h_c`` itself).
    poses : array_like, shape (P, n)
        Joint vectors, rad.
    W1, W2 : array_like, shape (m, m) or (m,)
        Weights of eq. (5); a vector is a diagonal.
    labels : sequence of str, optional
        One per pose.
    max_condition : float
        Poses whose J_c has a larger 2-norm condition number are marked ``singular``.

    Returns
    -------
    PlantBatch

    Raises
    ------
    SingularPoseError
        J_c is not square (N ≠ n): no pose can be linearised.
    DimensionError
        Wrong shape of ``poses``, ``W1`` or ``W2``.
    """
    robot = h_c.robot
    n, N, m = robot.n, h_c.dim, h_d.dim
    Qs = _poses_array(poses, n)
    P = Qs.shape[0]
    if N != n:
        raise SingularPoseError(
            f"J_c is {N}×{n}, not square — the operation space must have as many coordinates as the "
            f"robot has joints ({n}) (Larby & Forni §IV-A)",
            pose_index=None, q=None, condition_number=float("inf"),
        )
    labels = list(labels) if labels is not None else [""] * P
    if len(labels) != P:
        raise DimensionError(f"Incompatible dimensions of labels: expected {P}, got {len(labels)}")
    W1m, W2m = weight_matrix("W1", W1, m), weight_matrix("W2", W2, m)

    # Pinocchio, pose by pose (exactly the calls of `linearize`).
    M = np.empty((P, n, n))
    Jc = np.empty((P, N, n))
    Jd = np.empty((P, m, n))
    z_c = np.empty((P, N))
    z_d = np.empty((P, m))
    same = h_d is h_c
    notes = [""] * P
    for i in range(P):
        q = Qs[i]
        M[i] = robot.mass_matrix(q)
        try:
            Jc[i] = h_c.jacobian(q)
            z_c[i] = h_c.value(q)
            if same:
                Jd[i] = Jc[i]
                z_d[i] = z_c[i]
            else:
                Jd[i] = h_d.jacobian(q)
                z_d[i] = h_d.value(q)
        except SingularPoseError as e:  # a map undefined at q (an orientation near the log map's cut)
            notes[i] = str(e)
            for X in (Jc, Jd, z_c, z_d):
                X[i] = np.nan
    mapped = np.array([not t for t in notes], dtype=bool)
    check_inertia(M, "pose", robot.name)

    # numpy, stacked over the poses.
    cond = np.full(P, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        if np.any(mapped):
            cond[mapped] = np.linalg.cond(Jc[mapped])
    singular = ~np.isfinite(cond) | (cond > max_condition)
    # Singular poses get J_c = I in the algebra (a batched solve stops on one singular slice)
    # and NaN in the results.
    Jc_ok = np.where(singular[:, None, None], np.eye(N)[None], Jc)
    Jd_ok = Jd if np.all(mapped) else np.where(mapped[:, None, None], Jd, 0.0)
    JcT = np.swapaxes(Jc_ok, 1, 2)
    Minv_JcT = np.linalg.solve(M, JcT)
    Lambda_inv = Jc_ok @ Minv_JcT
    Lambda_inv = 0.5 * (Lambda_inv + np.swapaxes(Lambda_inv, 1, 2))
    Lambda = np.linalg.inv(Lambda_inv)
    Lambda = 0.5 * (Lambda + np.swapaxes(Lambda, 1, 2))
    T = np.swapaxes(np.linalg.solve(JcT, np.swapaxes(Jd_ok, 1, 2)), 1, 2)  # J_d J_c⁻¹, (P, m, N)
    TT = np.swapaxes(T, 1, 2)

    A = np.block([[np.zeros((N, N)), np.eye(N)], [np.zeros((N, N)), np.zeros((N, N))]])
    B1 = np.zeros((P, 2 * N, N))
    B1[:, N:, :] = Lambda_inv
    B2 = np.zeros((P, 2 * N, m))
    B2[:, N:, :] = Lambda_inv @ TT
    C = np.zeros((P, 2 * m, 2 * N))
    C[:, :m, :N] = W1m @ T
    C[:, m:, N:] = W2m @ T
    if np.any(singular):
        for X in (B1, B2, C, Lambda):
            X[singular] = np.nan
    return PlantBatch(
        q=Qs, A=A, B1=B1, B2=B2, C=C, Lambda=Lambda, M=M, Jc=Jc, Jd=Jd, z_c=z_c, z_d=z_d,
        cond_Jc=cond, singular=singular, labels=labels, max_condition=float(max_condition), notes=notes,
    )
