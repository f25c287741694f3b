"""Passivity of a linear model G(s) = C (sI - A)^-1 B + D, supply rate y^T u.

Two independent tests of the same property:

* :func:`kyp_passivity_sdp`: the Kalman-Yakubovich-Popov (positive-real) lemma
  as an SDP in Drake's MathematicalProgram, solved by an SDP solver that ships
  with Drake (Clarabel, else SCS). It looks for P = P^T with

      P >= t I,   -[[A^T P + P A,  P B - C^T], [B^T P - C,  -(D + D^T) - 2 delta I]] >= t I

  and maximizes t. t* > 0 certifies (strict KYP lemma) that A is Hurwitz and
  G + delta I is strictly positive real, i.e. G is passive up to the tolerance
  delta, with storage V(x) = 1/2 x^T P x (P is returned, and checked again with
  numpy eigenvalues, independent of the solver's tolerances). t* <= 0 means no
  such storage exists: "infeasible", reported with the solver's status and t*.
* :func:`frequency_passivity_test`: the Hermitian part (G(jw) + G(jw)^H) / 2 has
  minimum eigenvalue >= -delta on a log grid (default 1e-3 .. 1e4 rad/s, plus
  the natural frequencies of A's modes) and at w = infinity (D + D^T). The
  frequency condition characterizes passivity only for a stable G, so the
  test also requires A Hurwitz (an unstable loop can have a positive real part
  on the imaginary axis and still not be passive).

Both work on the same normalized model (:func:`normalize`): inputs/outputs
scaled by a congruence u = S u~, y~ = S y / gamma (supply scales by 1/gamma, so
passivity is unchanged) that makes the diagonal peak gains 1 and the peak gain
gamma 1, and, for Hurwitz A, a balanced realization (equal controllability and
observability Gramians; states with Hankel singular value below 1e-9 of the
largest are dropped: uncontrollable from u or unobservable in y, e.g. a
trajectory filter). delta is therefore relative to the peak gain (default 1e-3).
A lossless (undamped) mode is not certified: the test is strict.
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

DEFAULT_TOLERANCE = 1e-3
DEFAULT_GRID = (1e-3, 1e4, 400)
#: above this many states, a model with a non-Hurwitz A is not sent to the SDP solver
#: (no strict KYP certificate exists; the symbolic program would be slow)
SDP_MAX_UNSTABLE_STATES = 30
#: above this many states (after the Hankel reduction) no model is sent to the SDP
#: solver: the interior-point cost grows like states^6 (55 states, e.g. Giusti's
#: fwd-ID/PB loop with its Kalman filter, ran over 10 minutes on a 2-core machine
#: with Clarabel and with SCS); the frequency-domain test still runs
SDP_MAX_STATES = 40


# -- frequency response ------------------------------------------------------------
def frequency_response(A, B, C, D, w) -> np.ndarray:
    """G(j w_k) for every w_k: array (len(w), p, m)."""
    A, B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C, D))
    n = A.shape[0]
    w = np.asarray(w, float)
    if n == 0:
        return np.broadcast_to(D, (len(w),) + D.shape).astype(complex)
    lhs = 1j * w[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(lhs, np.broadcast_to(B, (len(w),) + B.shape).astype(complex))
    return C[None] @ X + D[None]


def frequency_grid(A, w_min: float, w_max: float, num: int) -> np.ndarray:
    """Log grid plus, for every mode lambda of A, abs(lambda) and 41 points across
    its resonance abs(Im lambda) +- 4 abs(Re lambda) (where a lightly damped mode's
    phase turns), all within [w_min, w_max]."""
    w = np.logspace(np.log10(w_min), np.log10(w_max), num)
    if np.asarray(A).size:
        lam = np.linalg.eigvals(A)
        lam = lam[lam.imag >= 0]
        band = np.abs(lam.imag)[:, None] + np.abs(lam.real)[:, None] * np.linspace(-4, 4, 41)
        extra = np.concatenate([np.abs(lam), band.ravel()])
        extra = extra[(extra >= w_min) & (extra <= w_max)]
        w = np.unique(np.concatenate([w, extra]))
    return w


# -- normalization -----------------------------------------------------------------
@dataclasses.dataclass
class NormalizedModel:
    """(A, B, C, D) in normalized coordinates and the maps back.

    Original x = T z (z the reduced, balanced state, dim r <= n), u = S u~,
    y~ = S y / gamma. A storage z^T P z / 2 of the normalized model is the
    storage x^T (gamma W^T P W) x / 2 of the original, W = T^+ (r x n).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    T: np.ndarray  # n x r
    W: np.ndarray  # r x n, W T = I
    S: np.ndarray  # m (diagonal entries)
    gamma: float
    hankel: Optional[np.ndarray]  # Hankel singular values (balanced case)
    balanced: bool
    dropped_states: int


def _psd_factor(X):
    """L with L L^T = X for a symmetric PSD X (negative eigenvalues clipped)."""
    lam, U = np.linalg.eigh(0.5 * (X + X.T))
    return U * np.sqrt(np.clip(lam, 0.0, None))


def _osborne(A, iterations: int = 20):
    """Diagonal similarity d with d^-1 A d roughly balanced (row/column norms)."""
    n = A.shape[0]
    d = np.ones(n)
    M = A.copy()
    for _ in range(iterations):
        for i in range(n):
            c = np.linalg.norm(np.delete(M[:, i], i))
            r = np.linalg.norm(np.delete(M[i, :], i))
            if c > 0 and r > 0:
                f = np.sqrt(r / c)
                d[i] *= f
                M[:, i] *= f
                M[i, :] /= f
    return d


def normalize(A, B, C, D, grid=DEFAULT_GRID, hankel_tol: float = 1e-9) -> NormalizedModel:
    """Scale inputs/outputs and balance the realization (module docstring)."""
    from pydrake.math import RealContinuousLyapunovEquation

    A, B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C, D))
    n, m = A.shape[0], B.shape[1]
    if C.shape[0] != m:
        raise ValueError(f"passivity needs a square G: {C.shape[0]} outputs, {m} inputs")
    w = frequency_grid(A, *grid)
    G = frequency_response(A, B, C, D, w)
    row = np.max(np.linalg.norm(G, axis=2), axis=0)  # peak |G_i,:|
    col = np.max(np.linalg.norm(G, axis=1), axis=0)  # peak |G_:,i|
    d = np.sqrt(row * col)
    d = np.where(d > 1e-12 * max(d.max(), 1e-300), d, max(d.max(), 1.0))
    S = 1.0 / np.sqrt(d)
    Gs = S[None, :, None] * G * S[None, None, :]
    gamma = float(np.max(np.linalg.svd(Gs, compute_uv=False)))
    gamma = gamma if gamma > 0 else 1.0
    Bs = B * S[None, :]
    Cs = (S[:, None] * C) / gamma
    Ds = (S[:, None] * D * S[None, :]) / gamma

    def transformed(Tm, Wm, hankel, dropped_states):
        """The scaled model in the state coordinates x = Tm z (Wm = left inverse)."""
        return NormalizedModel(
            A=Wm @ A @ Tm,
            B=Wm @ Bs,
            C=Cs @ Tm,
            D=Ds,
            T=Tm,
            W=Wm,
            S=S,
            gamma=gamma,
            hankel=hankel,
            balanced=hankel is not None,
            dropped_states=dropped_states,
        )

    hurwitz = n > 0 and bool(np.all(np.linalg.eigvals(A).real < 0))
    if hurwitz:
        try:
            Wc = RealContinuousLyapunovEquation(A.T, Bs @ Bs.T)  # A Wc + Wc A^T + B B^T = 0
            Wo = RealContinuousLyapunovEquation(A, Cs.T @ Cs)  # A^T Wo + Wo A + C^T C = 0
            Lc, Lo = _psd_factor(Wc), _psd_factor(Wo)
            U, sig, Vt = np.linalg.svd(Lo.T @ Lc)
            keep = sig > hankel_tol * max(sig[0], 1e-300)
            U, sig, Vt = U[:, keep], sig[keep], Vt[keep]
            Tm = Lc @ Vt.T / np.sqrt(sig)[None, :]
            Wm = (U / np.sqrt(sig)[None, :]).T @ Lo.T
            return transformed(Tm, Wm, hankel=sig, dropped_states=int(n - keep.sum()))
        except (RuntimeError, ValueError, np.linalg.LinAlgError):
            pass
    dg = _osborne(A) if n else np.ones(0)
    return transformed(np.diag(dg), np.diag(1.0 / dg), hankel=None, dropped_states=0)


# -- frequency test ----------------------------------------------------------------
@dataclasses.dataclass
class FrequencyResult:
    """Hermitian-part test on the normalized model (values relative to the peak gain)."""

    passive: bool
    hurwitz: bool
    min_hermitian_eig: float  # min over the grid and w = inf
    worst_frequency: float  # rad/s (inf: the feedthrough)
    tolerance: float
    w_min: float
    w_max: float
    num_frequencies: int

    def to_json(self) -> dict:
        return {
            k: (float(v) if isinstance(v, (float, np.floating)) else v)
            for k, v in dataclasses.asdict(self).items()
        }


def frequency_passivity_test(
    A,
    B,
    C,
    D,
    tol: float = DEFAULT_TOLERANCE,
    grid=DEFAULT_GRID,
    normalized: Optional[NormalizedModel] = None,
) -> FrequencyResult:
    """min eig of the Hermitian part of G(jw) >= -tol on a log grid, and A Hurwitz."""
    A = np.atleast_2d(np.asarray(A, float))
    nm = normalized or normalize(A, B, C, D, grid)
    hurwitz = A.size == 0 or bool(np.all(np.linalg.eigvals(A).real < 0))
    # Evaluate on the unreduced, io-scaled model: the test must not depend on balancing.
    Bs = np.asarray(B, float) * nm.S[None, :]
    Cs = (nm.S[:, None] * np.asarray(C, float)) / nm.gamma
    w = frequency_grid(A, *grid)
    G = frequency_response(A, Bs, Cs, nm.D, w)
    H = 0.5 * (G + np.conj(np.transpose(G, (0, 2, 1))))
    mins = np.linalg.eigvalsh(H)[:, 0]
    k = int(np.argmin(mins))
    worst, wf = float(mins[k]), float(w[k])
    h_inf = float(np.linalg.eigvalsh(0.5 * (nm.D + nm.D.T))[0]) if nm.D.size else 0.0
    if h_inf < worst:
        worst, wf = h_inf, float("inf")
    return FrequencyResult(
        passive=bool(hurwitz and worst >= -tol),
        hurwitz=hurwitz,
        min_hermitian_eig=worst,
        worst_frequency=wf,
        tolerance=tol,
        w_min=grid[0],
        w_max=grid[1],
        num_frequencies=len(w),
    )


# -- KYP SDP -----------------------------------------------------------------------
@dataclasses.dataclass
class SdpResult:
    """Outcome of the KYP-lemma SDP (see module docstring)."""

    passive: bool
    solver: str
    status: str  # the solver's SolutionResult, e.g. "kSolutionFound"
    margin: Optional[float]  # t*, in the normalized model (> 0: certificate)
    verified: bool  # numpy eigenvalues confirm P > 0 and the LMI < 0 (normalized)
    storage: Optional[np.ndarray]  # P in the original coordinates (V = 1/2 x^T P x)
    tolerance: float
    states: int  # states in the SDP (after dropping Hankel values ~ 0)
    dropped_states: int
    lmi_max_eig: Optional[float]  # max eig of the KYP matrix with the returned P (normalized)
    p_min_eig: Optional[float]  # min eig of P (normalized)
    note: str = ""

    def to_json(self) -> dict:
        out = dataclasses.asdict(self)
        out.pop("storage")
        out["storage_min_eig"] = (
            None if self.storage is None else float(np.linalg.eigvalsh(self.storage)[0])
        )
        out["storage_max_eig"] = (
            None if self.storage is None else float(np.linalg.eigvalsh(self.storage)[-1])
        )
        return out

    @property
    def verdict(self) -> str:
        if self.status == "not solved (too many states)":
            return f"not decided ({self.status}: {self.states} > {SDP_MAX_STATES})"
        if self.status.startswith("not solved"):
            return f"infeasible ({self.status}: no P exists)"
        if self.passive:
            return f"feasible (t* = {self.margin:.2e}, {self.solver} {self.status})"
        if self.margin is None:
            return f"failed ({self.solver} {self.status})"
        return f"infeasible (t* = {self.margin:.2e} <= 0, {self.solver} {self.status})"


def _kyp_matrix(A, B, C, D, P, delta):
    m = B.shape[1]
    return np.block(
        [
            [A.T @ P + P @ A, P @ B - C.T],
            [B.T @ P - C, -(D + D.T) - 2.0 * delta * np.eye(m)],
        ]
    )


def _kyp_expressions(A, B, C, D, P, delta, r, m):
    if not r:
        return (-(D + D.T) - 2.0 * delta * np.eye(m)).astype(object)
    return np.block(
        [
            [A.T @ P + P @ A, P @ B - C.T],
            [B.T @ P - C, -(D + D.T) - 2.0 * delta * np.eye(m)],
        ]
    )


def _minus_diag(X, t):
    """X - t I for a matrix of symbolic expressions (no float NaN arithmetic)."""
    X = np.array(X, dtype=object)
    for i in range(X.shape[0]):
        X[i, i] = X[i, i] - t
    return X


def _solvers(preference):
    from pydrake.solvers import ClarabelSolver, ScsSolver

    table = {"clarabel": ClarabelSolver, "scs": ScsSolver}
    order = [preference] + [k for k in table if k != preference]
    return [(k, table[k]()) for k in order if k in table and table[k]().available()]


def kyp_passivity_sdp(
    A,
    B,
    C,
    D,
    tol: float = DEFAULT_TOLERANCE,
    solver: str = "clarabel",
    normalized: Optional[NormalizedModel] = None,
    grid=DEFAULT_GRID,
) -> SdpResult:
    """The KYP-lemma SDP (module docstring) with Drake's MathematicalProgram.

    ``solver``: "clarabel" (default) or "scs"; the other is tried if the first
    fails to return a solution.
    """
    from pydrake.solvers import MathematicalProgram

    nm = normalized or normalize(A, B, C, D, grid)
    An, Bn, Cn, Dn = nm.A, nm.B, nm.C, nm.D
    r, m = An.shape[0], Bn.shape[1]
    if r > SDP_MAX_UNSTABLE_STATES:
        lam_max = float(np.max(np.linalg.eigvals(An).real))
        if lam_max >= 0:
            # P > 0 with A^T P + P A < 0 implies A Hurwitz, so no certificate exists;
            # the symbolic SDP of a large unstable model would only confirm it slowly.
            return _no_certificate(
                "none",
                "not solved (A not Hurwitz)",
                tol,
                r,
                nm.dropped_states,
                f"A has an eigenvalue with real part {lam_max:+.4g} >= 0 and the model has "
                f"{r} > {SDP_MAX_UNSTABLE_STATES} states: the solver is not called (the "
                "strict KYP lemma requires A Hurwitz, so the SDP is infeasible)",
            )
    if r > SDP_MAX_STATES:
        return _no_certificate(
            "none",
            "not solved (too many states)",
            tol,
            r,
            nm.dropped_states,
            f"the reduced model has {r} > {SDP_MAX_STATES} states: the SDP is not solved "
            "(its cost grows like states^6); no certificate, the frequency-domain test "
            "decides alone",
        )
    last = None
    for name, slv in _solvers(solver):
        prog = MathematicalProgram()
        P = prog.NewSymmetricContinuousVariables(r, "P") if r else np.zeros((0, 0))
        t = prog.NewContinuousVariables(1, "t")[0]
        if r:
            prog.AddPositiveSemidefiniteConstraint(_minus_diag(P, t))
        # -KYP(P) - t I >= 0 (a matrix of affine expressions in P and t). numpy's
        # object-dtype matmul raises spurious "invalid value" warnings here.
        with np.errstate(all="ignore"):
            K = _kyp_expressions(An, Bn, Cn, Dn, P, tol, r, m)
            prog.AddPositiveSemidefiniteConstraint(_minus_diag(-K, t))
        prog.AddLinearConstraint(t <= 1.0)
        prog.AddLinearCost(-t)
        from pydrake.solvers import SolverOptions

        opts = SolverOptions()
        # Bounded effort: an ill-conditioned (e.g. unstable, unbalanced) problem
        # ends with the solver's "iteration limit" status instead of running on.
        opts.SetOption(
            slv.solver_id(),
            "max_iter" if name == "clarabel" else "max_iters",
            200 if name == "clarabel" else 20000,
        )
        res = slv.Solve(prog, None, opts)
        status = str(res.get_solution_result()).split(".")[-1]
        if not res.is_success():
            last = _no_certificate(
                name, status, tol, r, nm.dropped_states, "the solver returned no solution"
            )
            continue
        t_opt = float(res.GetSolution(t))
        Pn = res.GetSolution(P) if r else np.zeros((0, 0))
        Pn = 0.5 * (Pn + Pn.T)
        lmi = float(np.linalg.eigvalsh(_kyp_matrix(An, Bn, Cn, Dn, Pn, tol))[-1])
        pmin = float(np.linalg.eigvalsh(Pn)[0]) if r else np.inf
        verified = bool(lmi < 0 and pmin > 0)
        passive = bool(t_opt > 0 and verified)
        storage = nm.gamma * nm.W.T @ Pn @ nm.W if passive else None
        note = ""
        if t_opt > 0 and not verified:
            note = "solver reports t* > 0 but the returned P fails the eigenvalue check"
        return SdpResult(
            passive,
            name,
            status,
            t_opt,
            verified,
            storage,
            tol,
            r,
            nm.dropped_states,
            lmi,
            pmin if r else None,
            note,
        )
    return (
        last
        if last is not None
        else _no_certificate(
            "none",
            "no SDP solver available",
            tol,
            r,
            nm.dropped_states,
            "neither Clarabel nor SCS is available",
        )
    )


def _no_certificate(solver, status, tol, states, dropped, note) -> SdpResult:
    """An SdpResult without a solution (not passive, nothing verified)."""
    return SdpResult(
        False, solver, status, None, False, None, tol, states, dropped, None, None, note
    )


@dataclasses.dataclass
class PassivityResult:
    sdp: SdpResult
    frequency: FrequencyResult
    normalized: NormalizedModel


def passivity(
    A, B, C, D, tol: float = DEFAULT_TOLERANCE, grid=DEFAULT_GRID, solver: str = "clarabel"
) -> PassivityResult:
    """Both tests on one normalization."""
    nm = normalize(A, B, C, D, grid)
    return PassivityResult(
        sdp=kyp_passivity_sdp(A, B, C, D, tol, solver, normalized=nm, grid=grid),
        frequency=frequency_passivity_test(A, B, C, D, tol, grid, normalized=nm),
        normalized=nm,
    )
