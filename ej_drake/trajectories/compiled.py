"""The desired signal in numba, from the same coefficients as the C++ sources.

A via-point trajectory (:func:`~ej_drake.trajectories.septic.septic_via_point_trajectory`)
is a Drake ``PiecewisePolynomial``; a hold a ``ConstantVectorSource``. For a
compiled control step (the fused stack, :mod:`ej_drake.scenario.fused_stack`)
:func:`desired_tables` reads the breaks and the ascending local-time coefficients
*out of* that PiecewisePolynomial (nothing is recomputed: the septic blend's
coefficients are those of :func:`~ej_drake.trajectories.septic.septic_segment_coefficients`),
and :func:`desired_nb` evaluates

    desired(t) = [q_d; qd_d; qdd_d; q3_d; q4_d]  (5n; rad, rad/s, ..., rad/s^4)

the way Drake's ``PiecewisePolynomial::EvalDerivative`` does, so that both give
the same bits (tested, tests/test_fused_stack.py): time clamped to the domain, the
segment whose start is the last break <= t (right-hand values at a break),
Drake's ``Polynomial::EvaluateUnivariate`` term by term in ascending degree, the
coefficient times (p)(p-1)...(p-k+1) and ``pow(x, p - k)`` (libm's pow; the
exponent is read from the float table ``E`` so that LLVM does not turn the call
into repeated products, which round differently).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["desired_tables", "desired_nb", "EXPONENTS"]

#: Float exponents 0..15 for :func:`desired_nb` (module docstring).
EXPONENTS = np.arange(16.0)


def desired_tables(info):
    """(breaks (S + 1,), coefficients (S, n, D)) of a TrajectoryInfo of kind
    "via_points" (its PiecewisePolynomial) or "hold" (one constant segment); None
    for a kind without a compiled form (Ott's filtered step)."""
    if info.kind == "hold":
        q = np.asarray(info.q_initial, float)
        return np.array([0.0, 1.0]), q.reshape(1, -1, 1).copy()
    if info.kind != "via_points":
        return None
    pp = info.trajectory
    segments, n = pp.get_number_of_segments(), pp.rows()
    polys = [[pp.getPolynomial(s, i, 0) for i in range(n)] for s in range(segments)]
    degree = max(p.GetDegree() for row in polys for p in row)
    coeffs = np.zeros((segments, n, degree + 1))
    for s, row in enumerate(polys):
        for i, p in enumerate(row):
            c = np.asarray(p.GetCoefficients(), float).reshape(-1)
            coeffs[s, i, : c.size] = c
    return np.asarray(pp.get_segment_times(), float), coeffs


@njit(cache=True)
def desired_nb(breaks, coeffs, E, t, out):
    """desired(t) (5n) into ``out`` from :func:`desired_tables` (module docstring);
    ``E`` is :data:`EXPONENTS`."""
    segments, n, deg = coeffs.shape[0], coeffs.shape[1], coeffs.shape[2]
    tc = min(max(t, breaks[0]), breaks[segments])
    s = np.searchsorted(breaks, tc, side="right") - 1
    s = min(max(s, 0), segments - 1)
    x = tc - breaks[s]
    for k in range(5):
        for i in range(n):
            v = 0.0
            for p in range(k, deg):
                c = coeffs[s, i, p]
                if c == 0.0:
                    continue
                for m in range(k):
                    c *= p - m
                e = p - k
                if e == 0:
                    v += c
                elif e == 1:
                    v += c * x
                else:
                    v += c * math.pow(x, E[e])
            out[k * n + i] = v
