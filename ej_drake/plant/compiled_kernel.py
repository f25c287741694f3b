"""Compiled (numba) step of the compiled elastic-joint plant: f(z, u) and its fixed-step schemes.

The state is z = [q; v; theta; theta_dot] (robot-local order = Drake's velocity
order, see :mod:`ej_drake.plant.compiled_plant`). Nothing physical is written
here; the right-hand side f is made of the two kernels that already define it:

* the motor side (rotors, springs psi, spring damping d_s, smoothed Coulomb and
  viscous friction, passive springs, tau_ext): the continuous plant's own kernel
  :func:`ej_drake.plant.motor_side_compiled.rates_and_force`, which returns
  [theta_dot; theta_ddot; tau_link] (Giusti (1)-(3), Keppler (1), Ott (1));
* the links: the dynamics core's forward dynamics (CRBA, Cholesky),
  qdd = M(q)^-1 (tau_link - C(q, v) v - g(q) - D v)   (Giusti (15)),
  :func:`ej_drake.dynamics.forward_numba.forward_series` at order 0.

So f(z, u, tau_ext) = [v; qdd; theta_dot; theta_ddot], the continuous plant's
time derivative (tests/test_compiled_plant.py compares the two to 1e-10).

:func:`rk3_steps` advances z by Kutta's third-order rule with the input held,
stage for stage what Drake's ``RungeKutta3Integrator::DoStep`` computes at a fixed
step h (Drake's systems/analysis/runge_kutta3_integrator.cc):

    k1 = f(z0),  k2 = f(z0 + h/2 k1),  k3 = f(z0 - h k1 + 2 h k2),
    z1 = z0 + h/6 k1 + 4 h/6 k2 + h/6 k3,

with the sums accumulated in Drake's order (PlusEqScaled adds one scaled term
at a time).

:func:`semi_explicit_euler_steps` is the cheap scheme (one evaluation of f per step
instead of three), stage for stage what Drake's ``SemiExplicitEulerIntegrator::DoStep``
computes on the continuous plant's Diagram (systems/analysis/
semi_explicit_euler_integrator-inl.h), where q, v are the MultibodyPlant's
generalized coordinates and [theta; theta_dot] the motor Integrator's
miscellaneous state:

    k = f(z0),  v1 = v0 + h qdd,  [theta; theta_dot]_1 = [theta; theta_dot]_0 + h k_m,
    q1 = q0 + h v1

(revolute and prismatic joints: qdot = v). First order; docs/plant.md measures what
it gives up and what it gains.

Two schemes of our own, which Drake does not have (no continuous plant to equal;
docs/plant.md measures them against the tight reference), both on the second-order
structure of z: positions p = [q; theta], velocities w = [v; theta_dot], a(p, w)
the acceleration part of f (qdd and theta_ddot), u and tau_ext held:

* :func:`velocity_verlet_steps`, kick-drift-kick (two evaluations per step):

      a0 = a(p0, w0),  w_h = w0 + h/2 a0,  p1 = p0 + h w_h,
      a1 = a(p1, w0 + h a0),  w1 = w_h + h/2 a1.

  Second order. Where a does not depend on w it is the Stoermer-Verlet method in
  velocity form (symplectic; an undamped oscillation is stable for omega h < 2,
  RK3 for omega h < sqrt(3)); the velocity-dependent terms (Coriolis, damping,
  friction) are evaluated at the Euler-predicted velocity w0 + h a0, an O(h^2)
  error in a, so the order stays two.
* :func:`leapfrog_steps`, drift-kick-drift (one evaluation per step, as
  semi-explicit Euler):

      p_h = p0 + h/2 w0,  a = a(p_h, w0),  w1 = w0 + h a,  p1 = p_h + h/2 w1.

  Second order where a does not depend on w; the velocity-dependent terms are taken
  at w0, which makes it first order overall, with a smaller error constant than
  semi-explicit Euler's (docs/plant.md: 11x smaller on the 7-DoF arm without Coulomb
  friction, 3.3x with it).
"""

from __future__ import annotations

from numba import njit

from ej_drake.dynamics.forward_numba import forward_series
from ej_drake.dynamics.tree import tree_views
from ej_drake.plant.motor_side_compiled import rates_and_force

#: The fixed-step schemes of the compiled plant (``simulator.integration_scheme``),
#: in the order of the ``scheme`` index of :func:`batch_steps`: two of Drake's, then
#: :data:`OWN_SCHEMES`.
SCHEMES = ("runge_kutta3", "semi_explicit_euler", "velocity_verlet", "leapfrog")

#: The schemes Drake does not have (module docstring): ``plant: compiled`` only.
OWN_SCHEMES = SCHEMES[2:]


def scratch_size(n: int, n_e: int, n_m: int) -> int:
    """Length of the float scratch buffer ``W`` of :func:`rk3_steps` for a robot of
    n joints, n_e elastic and n_m measured ones."""
    nz = 2 * n + 2 * n_e
    return (nz + n_m) + (2 * n_e + n) + 2 * n + 5 * nz + n


@njit(cache=True)
def derivatives(z, u, ext, idata, fbuf, flayout, ip, fp, W, zdot):
    """zdot = f(z, u, ext) (module docstring) into ``zdot``; W scratch
    (:func:`scratch_size`), whose first part it uses."""
    fd, g, work, sw, xm, ic, mm, lm, tauc = tree_views(fbuf, flayout)
    n = idata.shape[0]
    n_e = ip[1]
    n_m = u.shape[0]
    nz = 2 * n + 2 * n_e
    s = W[: nz + n_m]  # MotorSide's input [q; v; theta; theta_dot; u]
    o = nz + n_m
    rf = W[o : o + 2 * n_e + n]  # [theta_dot; theta_ddot; tau_link]
    o += 2 * n_e + n
    tau = W[o : o + n].reshape(1, n)
    o += n
    qdd = W[o : o + n].reshape(1, n)
    for i in range(nz):
        s[i] = z[i]
    for i in range(n_m):
        s[nz + i] = u[i]
    rates_and_force(s, ext, rf, ip, fp)
    for i in range(n):
        tau[0, i] = rf[2 * n_e + i]
    forward_series(
        idata, fd, g, work, sw, xm, ic, mm, lm, tauc, s[:n], s[n : 2 * n], tau, True, True, qdd
    )
    for i in range(n):
        zdot[i] = z[n + i]
        zdot[n + i] = qdd[0, i]
    for k in range(2 * n_e):
        zdot[2 * n + k] = rf[k]


@njit(cache=True)
def spring_torques(z, ip, fp, W, out):
    """tau_e = psi(theta - q) + d_s (theta_dot - q_dot) (n_e) into ``out``: the motor
    side kernel's link torque on the elastic joints with u = 0 and tau_ext = 0
    (there it is tau_e alone)."""
    n, n_e, n_m = ip[0], ip[1], ip[1] + ip[2]
    nz = 2 * n + 2 * n_e
    s = W[: nz + n_m]
    rf = W[nz + n_m : nz + n_m + 2 * n_e + n]
    zero = W[nz + n_m + 2 * n_e + n : nz + n_m + 2 * n_e + 2 * n]
    for i in range(nz):
        s[i] = z[i]
    for i in range(n_m):
        s[nz + i] = 0.0
    for i in range(n):
        zero[i] = 0.0
    rates_and_force(s, zero, rf, ip, fp)
    o = 6  # rates_and_force's index layout: the elastic joints come first
    for k in range(n_e):
        out[k] = rf[2 * n_e + ip[o + k]]


@njit(cache=True)
def step_scratch(idata, ip, u, W):
    """(nz, then five nz-long vectors of the scratch W after the part
    :func:`derivatives` uses): the step functions' state and stage buffers."""
    n, n_e, n_m = idata.shape[0], ip[1], u.shape[0]
    nz = 2 * n + 2 * n_e
    o = (nz + n_m) + (2 * n_e + n) + 2 * n
    return (
        nz, W[o : o + nz], W[o + nz : o + 2 * nz], W[o + 2 * nz : o + 3 * nz],
        W[o + 3 * nz : o + 4 * nz], W[o + 4 * nz : o + 5 * nz],
    )  # fmt: skip


@njit(cache=True)
def _store(x0, nz, ip, fp, W, out):
    """The step functions' end: z = x0[:nz] into ``out[:nz]`` and the spring torques
    there into ``out[nz:]``."""
    for i in range(nz):
        out[i] = x0[i]
    spring_torques(x0, ip, fp, W, out[nz:])


@njit(cache=True)
def rk3_steps(x, u, ext, h, substeps, idata, fbuf, flayout, ip, fp, W, out):
    """``substeps`` RK3 steps of length h from z = x[:nz] with u and ext held (module
    docstring) into ``out[:nz]``, and the spring torques there into ``out[nz:]``
    (nz = 2n + 2n_e; x and out are the plant's state vector [z; tau_e])."""
    nz, x0, k1, k2, k3, xs = step_scratch(idata, ip, u, W)
    for i in range(nz):
        x0[i] = x[i]
    h2 = h / 2
    h6 = h / 6.0
    for _ in range(substeps):
        derivatives(x0, u, ext, idata, fbuf, flayout, ip, fp, W, k1)
        for i in range(nz):
            xs[i] = x0[i] + h2 * k1[i]
        derivatives(xs, u, ext, idata, fbuf, flayout, ip, fp, W, k2)
        for i in range(nz):
            xs[i] = x0[i] + -h * k1[i]
            xs[i] += 2 * h * k2[i]
        derivatives(xs, u, ext, idata, fbuf, flayout, ip, fp, W, k3)
        for i in range(nz):
            x0[i] += h6 * k1[i]
            x0[i] += 4 * h6 * k2[i]
            x0[i] += h6 * k3[i]
    _store(x0, nz, ip, fp, W, out)


@njit(cache=True)
def semi_explicit_euler_steps(x, u, ext, h, substeps, idata, fbuf, flayout, ip, fp, W, out):
    """``substeps`` semi-explicit Euler steps of length h (module docstring), as
    :func:`rk3_steps` (same arguments and outputs)."""
    nz, x0, k, _, _, _ = step_scratch(idata, ip, u, W)
    n, n_e = idata.shape[0], ip[1]
    for i in range(nz):
        x0[i] = x[i]
    for _ in range(substeps):
        derivatives(x0, u, ext, idata, fbuf, flayout, ip, fp, W, k)
        for i in range(n):  # v first, then q with the new v
            x0[n + i] += h * k[n + i]
        for i in range(2 * n_e):  # the motor Integrator's state: explicit Euler
            x0[2 * n + i] += h * k[2 * n + i]
        for i in range(n):
            x0[i] += h * x0[n + i]
    _store(x0, nz, ip, fp, W, out)


@njit(cache=True)
def _pair(k, n, n_e):
    """(position index, velocity index) in z = [q; v; theta; theta_dot] of the k-th of
    the n + n_e second-order coordinates [q; theta]."""
    if k < n:
        return k, n + k
    return n + k, n + n_e + k


@njit(cache=True)
def velocity_verlet_steps(x, u, ext, h, substeps, idata, fbuf, flayout, ip, fp, W, out):
    """``substeps`` velocity Verlet steps of length h (module docstring), as
    :func:`rk3_steps` (same arguments and outputs)."""
    nz, x0, a0, a1, _, xs = step_scratch(idata, ip, u, W)
    n, n_e = idata.shape[0], ip[1]
    for i in range(nz):
        x0[i] = x[i]
    h2 = h / 2
    for _ in range(substeps):
        derivatives(x0, u, ext, idata, fbuf, flayout, ip, fp, W, a0)
        for k in range(n + n_e):
            p, w = _pair(k, n, n_e)
            wh = x0[w] + h2 * a0[w]
            xs[p] = x0[p] + h * wh
            xs[w] = x0[w] + h * a0[w]  # the predicted velocity a1 is evaluated at
            x0[w] = wh
        derivatives(xs, u, ext, idata, fbuf, flayout, ip, fp, W, a1)
        for k in range(n + n_e):
            p, w = _pair(k, n, n_e)
            x0[p] = xs[p]
            x0[w] += h2 * a1[w]
    _store(x0, nz, ip, fp, W, out)


@njit(cache=True)
def leapfrog_steps(x, u, ext, h, substeps, idata, fbuf, flayout, ip, fp, W, out):
    """``substeps`` leapfrog (drift-kick-drift) steps of length h (module docstring),
    as :func:`rk3_steps` (same arguments and outputs)."""
    nz, x0, a, _, _, xs = step_scratch(idata, ip, u, W)
    n, n_e = idata.shape[0], ip[1]
    for i in range(nz):
        x0[i] = x[i]
    h2 = h / 2
    for _ in range(substeps):
        for i in range(nz):
            xs[i] = x0[i]
        for k in range(n + n_e):
            p, w = _pair(k, n, n_e)
            xs[p] = x0[p] + h2 * x0[w]
        derivatives(xs, u, ext, idata, fbuf, flayout, ip, fp, W, a)
        for k in range(n + n_e):
            p, w = _pair(k, n, n_e)
            x0[w] += h * a[w]
            x0[p] = xs[p] + h2 * x0[w]
    _store(x0, nz, ip, fp, W, out)


#: The step functions, in :data:`SCHEMES` order.
_STEPS = (rk3_steps, semi_explicit_euler_steps, velocity_verlet_steps, leapfrog_steps)


def scheme_steps(scheme: str):
    """The step function (:func:`rk3_steps`, :func:`semi_explicit_euler_steps`,
    :func:`velocity_verlet_steps` or :func:`leapfrog_steps`) of a :data:`SCHEMES`
    name."""
    return _STEPS[scheme_index(scheme)]


def scheme_index(scheme: str) -> int:
    """The index of a :data:`SCHEMES` name (ValueError naming the schemes if not one)."""
    if scheme not in SCHEMES:
        raise ValueError(
            f"plant: compiled: simulator.integration_scheme '{scheme}' is not one of its "
            f"fixed-step schemes ({', '.join(SCHEMES)})"
        )
    return SCHEMES.index(scheme)


@njit(cache=True)
def batch_steps(
    x, u, ext, h, substeps, scheme, xo, uo, eo, idatas, fbufs, flayouts, ips, fps, Ws, out
):
    """The step function of :data:`SCHEMES` index ``scheme`` (:func:`rk3_steps` 0,
    :func:`semi_explicit_euler_steps` 1, :func:`velocity_verlet_steps` 2,
    :func:`leapfrog_steps` 3) for K
    robots in one call: copy k's state vector [z_k; tau_e_k] is ``x[xo[k]:xo[k+1]]``
    (into the same slice of ``out``), its motor torque ``u[uo[k]:uo[k+1]]`` and
    tau_ext ``ext[eo[k]:eo[k+1]]``; its tree, motor-side tables and scratch are entry
    k of the typed lists ``idatas`` ... ``Ws`` (each copy's own, as its plant alone
    holds them). Every copy advances by ``substeps`` steps of h, exactly as the
    step function advances it alone."""
    for k in range(xo.shape[0] - 1):
        a, b = xo[k], xo[k + 1]
        uk, ek = u[uo[k] : uo[k + 1]], ext[eo[k] : eo[k + 1]]
        if scheme == 0:
            rk3_steps(
                x[a:b], uk, ek, h, substeps, idatas[k], fbufs[k], flayouts[k], ips[k], fps[k],
                Ws[k], out[a:b],
            )  # fmt: skip
        elif scheme == 1:
            semi_explicit_euler_steps(
                x[a:b], uk, ek, h, substeps, idatas[k], fbufs[k], flayouts[k], ips[k], fps[k],
                Ws[k], out[a:b],
            )  # fmt: skip
        elif scheme == 2:
            velocity_verlet_steps(
                x[a:b], uk, ek, h, substeps, idatas[k], fbufs[k], flayouts[k], ips[k], fps[k],
                Ws[k], out[a:b],
            )  # fmt: skip
        else:
            leapfrog_steps(
                x[a:b], uk, ek, h, substeps, idatas[k], fbufs[k], flayouts[k], ips[k], fps[k],
                Ws[k], out[a:b],
            )  # fmt: skip
