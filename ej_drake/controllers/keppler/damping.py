"""Damping design for Keppler's controller: constant D, K_D or the modal design (38)-(40).

* :class:`ConstantDamping`: D = diag(d) (link side, Keppler Ass. 4) and
  K_D = diag(k_d) (motor side, Ass. 5), both constant; the case covered by
  Keppler's stability and passivity proofs (Prop. 1-2).
* :class:`ModalDamping`: Keppler Sec. VI-A. D from the linearised link
  dynamics (38), M(q) qdd + D qd + kappa(eta - q~) q~ = 0:

      D(eta, q~) = Q^-T diag(2 xi_D,i sqrt(lambda_i)) Q^-1                 Keppler (39)

  with the generalized eigenvalue problem kappa v = lambda M v and Q the matrix
  of eigenvectors normalised to Q^T M Q = I, so that Q^-T Q^-1 = M and
  Q^-T Lambda Q^-1 = kappa (the paper states "Q^T Q = M, kappa = Q^T Lambda Q"
  for the inverse matrix; (39) as printed needs this normalisation). K_D from
  (40), M_eta eta_dd + K_D eta_d + (kappa(eta - q~) + K_P) eta = 0 with
  M_eta = A^T B A (15), "analogously", i.e. the same formula with (M_eta,
  kappa(eta - q~) + K_P, xi_KD). Modes are taken in ascending lambda; xi may be
  one number or one per mode.

  State dependence: K_D may depend on the state (Keppler Ass. 5), so a modal
  K_D keeps Prop. 1-2. A state-dependent D does not: Keppler Remark 1 says
  stability for D(eta, q~) "has been only experimentally verified so far"
  (it is not known that (7) is then a diffeomorphism). Our implementation also
  leaves the time derivatives of D out of gamma and a_dot (they are not in the
  paper's (11)); the desired link dynamics (6) still hold exactly (eta solves
  (7) with the current D), the closed-loop motor dynamics (21) hold up to the
  neglected d/dt(D) q~dot terms.

The eigen-decompositions are SciPy's generalized ``eigh`` (LAPACK) and run on float values; for
AutoDiffXd inputs the gains are evaluated at the values (their derivatives are
dropped, consistent with treating D, K_D as frozen in the derivative terms).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

from ej_drake.dynamics import mass_matrix

__all__ = ["ConstantDamping", "ModalDamping", "modal_damping_matrix"]


def modal_damping_matrix(M, K, xi) -> np.ndarray:
    """D = Q^-T diag(2 xi_i sqrt(lambda_i)) Q^-1 for K v = lambda M v, Q^T M Q = I
    (Keppler (39)). M symmetric positive definite, K symmetric positive definite
    (raises ValueError otherwise); xi a number or one per mode (ascending lambda)."""
    M = np.asarray(M, float)
    K = np.asarray(K, float)
    # K Q = M Q diag(lam), lam ascending, Q^T M Q = I; LinAlgError if M is not PD.
    lam, Q = eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
    if np.min(lam) <= 0:
        raise ValueError(f"modal damping: stiffness not positive definite, eigenvalues {lam}")
    xi = np.broadcast_to(np.asarray(xi, float), lam.shape)
    MQ = M @ Q  # = Q^-T, since Q^T M Q = I
    return MQ @ np.diag(2.0 * xi * np.sqrt(lam)) @ MQ.T


class ConstantDamping:
    """Constant D = diag(d) and K_D = diag(k_d) (Nms/rad), positive definite."""

    state_dependent = False

    def __init__(self, d, k_d):
        self.d = np.asarray(d, float)
        self.k_d = np.asarray(k_d, float)
        for name, v in (("d", self.d), ("kd", self.k_d)):
            if not np.all(v > 0):
                raise ValueError(
                    f"Keppler: constant damping '{name}' must be > 0 on every joint "
                    f"(Ass. 4/5: positive definite), got {v}"
                )
        self._D = np.diag(self.d)
        self._KD = np.diag(self.k_d)

    def link_damping(self, tree, q, kappa_new) -> np.ndarray:
        return self._D

    def motor_damping(self, B, A, kappa_new, KP) -> np.ndarray:
        return self._KD


class ModalDamping:
    """Modal D(eta, q~) (Keppler (38)-(39)) and K_D (40); see module docstring."""

    state_dependent = True

    def __init__(self, xi_d, xi_kd):
        self.xi_d = np.asarray(xi_d, float)
        self.xi_kd = np.asarray(xi_kd, float)
        for name, v in (("xi_d", self.xi_d), ("xi_kd", self.xi_kd)):
            if not (np.all(v > 0) and np.all(np.isfinite(v))):
                from ej_drake.errors import ScenarioError

                raise ScenarioError(
                    f"modal damping factor is {v.tolist()}", key=name, allowed="finite and > 0"
                )
        self._q_cache = None  # M(q) is reused across the fixed-point iterations
        self._M_cache = None

    def link_damping(self, tree, q, kappa_new) -> np.ndarray:
        """D (n, n) from M(q) (dynamics core) and kappa(eta - q~) (floats)."""
        q = np.asarray(q, float)
        if self._q_cache is None or not np.array_equal(self._q_cache, q):
            self._q_cache, self._M_cache = q.copy(), mass_matrix(tree, q)
        M = self._M_cache
        return modal_damping_matrix(M, np.diag(kappa_new), self.xi_d)

    def motor_damping(self, B, A, kappa_new, KP) -> np.ndarray:
        """K_D (n, n) from M_eta = A^T B A (15) and kappa(eta - q~) + K_P (40)."""
        M_eta = np.diag(np.asarray(B, float) * np.asarray(A, float) ** 2)
        return modal_damping_matrix(M_eta, np.diag(kappa_new) + KP, self.xi_kd)
