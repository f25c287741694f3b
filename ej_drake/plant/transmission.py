"""The transmission of the discrete elastic-joint plant, in two forms.

:class:`PrimitiveTransmission` (linear springs): rotors and transmission of Drake
C++ systems beside the MultibodyPlant (its docstring). :class:`TransmissionForces`
(any spring; ``transmission="python"``): the rotors are bodies of the
MultibodyPlant (:mod:`ej_drake.plant.discrete_plant`), each on its own joint to the
world (no kinetic coupling to the links: the reduced model of Spong that the papers
use). What MultibodyPlant does not model is this element, evaluated once per step
from the plant's state and the motor torque, and applied as generalized force:

    tau_e = psi(theta - q) + d_s (theta_dot - q_dot)           (transmitted torque)
    link  (elastic):   tau_e                       + tau_ext
    rotor (elastic):   u_e - tau_e - g(theta_dot)
    link  (rigid):     u_r - g(q_dot)              + tau_ext
    link  (passive):   -psi_p(q)                   + tau_ext

The viscous friction beta_v and the passive joints' damping are MultibodyPlant joint
damping, which its discrete solver treats implicitly (in PrimitiveTransmission's
rotor step beta_v is implicit too). The springs, the spring damping and the smoothed
Coulomb friction g(w) = beta_c tanh(w / w_c) are explicit (evaluated at the start of
the step). tau_e and g are :func:`ej_drake.springs.motor_side.transmitted_torque`
and :func:`~ej_drake.springs.motor_side.smoothed_friction` with beta_v = 0 (the same
functions as the continuous plant's, compiled twins in the kernel). Explicit terms
bound the step: the fastest spring mode omega h and the Coulomb slope at rest,
lambda h = (beta_c / w_c) h / I (I the rotor's or the rigid joint's smallest
inertia), must stay below their stability limits;
:func:`ej_drake.plant.discrete_plant.check_time_step` refuses a step beyond them
with both numbers. (Putting part of the Coulomb slope into the implicit damping
would lift the limit, but adds an effective inertia of that damping times h to the
joint while it accelerates: on the 7-DoF arm's rotors 0.64 kg m^2 against B = 0.85,
an error we did not accept.)

.. pydrake_system::

    name: TransmissionForces
    input_ports:
    - state_and_torque
    - plant_state
    - external_torque (optional; zero when unconnected)
    output_ports:
    - generalized_force
    - spring_torque

Sizes: state_and_torque nq + nv + n_m = [the whole MultibodyPlant's state (links,
environment, rotors; rotors last); the motor torque u (Nm)], gathered by one C++
Multiplexer (one port read per step); plant_state nq + nv (the same state alone,
read by spring_torque only, which thus depends on no input torque); external_torque
n (robot-local);
generalized_force nv; spring_torque n_e (tau_e, what a torque sensor reads; it
depends on the state only).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydrake.systems.framework import BasicVector_, LeafSystem_

from ej_drake.scalars import float_classes, template_system
from ej_drake.springs.motor_side import (
    smoothed_friction,
    smoothed_friction_nb,
    transmitted_torque_nb,
)
from ej_drake.springs.polynomial import cubic_torque_nb


class TransmissionConfig:
    """What the element needs, from the MotorSide configuration of the same robot
    (springs, motor parameters) and the discrete plant's indices."""

    def __init__(self, side, nq, nv, rotor_q, rotor_v):
        self.side = side
        self.nq, self.nv = int(nq), int(nv)
        lay = side.layout
        self.q_link = np.asarray(lay.q_start, np.int64)
        self.v_link = np.asarray(lay.v_start, np.int64)
        self.rotor_q = np.asarray(rotor_q, np.int64)
        self.rotor_v = np.asarray(rotor_v, np.int64)
        coeffs = [s.cubic_coefficients() for s in side.springs]
        pcoeffs = [s.cubic_coefficients() for s in side.passive_springs]
        self.fast = None
        if all(c is not None for c in coeffs + pcoeffs):
            self.fast = self._pack(coeffs, pcoeffs)
        self.zero_ext = np.zeros(side.n)

    def _pack(self, coeffs, pcoeffs):
        s = self
        c = self.side
        ip = np.concatenate(
            [
                [c.n, c.n_e, len(c.rigid), len(c.passive), s.nq, s.nv],
                s.q_link[c.elastic],
                s.v_link[c.elastic],
                s.rotor_q,
                s.rotor_v,
                c.elastic_in_measured,
                s.v_link[c.rigid],
                c.rigid_in_measured,
                s.q_link[c.passive],
                s.v_link[c.passive],
                s.v_link,
            ]
        ).astype(np.int64)
        k = np.array(coeffs, float).reshape(-1, 2)
        pk = np.array(pcoeffs, float).reshape(-1, 2)
        fp = np.concatenate(
            [[c.w_c], k[:, 0], k[:, 1], c.d_s, c.fc_e, c.fc_r, pk[:, 0], pk[:, 1]]
        ).astype(np.float64)
        return ip, fp


@njit(cache=True)
def transmission_forces(x, u, ext, out, tau_out, ip, fp, clear):
    """Generalized force (nv) into ``out`` and tau_e (n_e) into ``tau_out`` (module
    docstring), from the plant state x, the motor torque u and ext (n). Writes every
    entry of this robot's joints and rotors; with ``clear`` it first zeroes ``out``
    (the first robot of a batch; environment bodies get no force here)."""
    n, ne, nr, npas, nq = ip[0], ip[1], ip[2], ip[3], ip[4]
    o = 6
    qe = ip[o : o + ne]
    o += ne
    ve = ip[o : o + ne]
    o += ne
    rq = ip[o : o + ne]
    o += ne
    rv = ip[o : o + ne]
    o += ne
    em = ip[o : o + ne]
    o += ne
    vr = ip[o : o + nr]
    o += nr
    rm = ip[o : o + nr]
    o += nr
    qp = ip[o : o + npas]
    o += npas
    vp = ip[o : o + npas]
    o += npas
    vl = ip[o : o + n]
    w_c = fp[0]
    f = 1
    k1 = fp[f : f + ne]
    f += ne
    k3 = fp[f : f + ne]
    f += ne
    d_s = fp[f : f + ne]
    f += ne
    fc_e = fp[f : f + ne]
    f += ne
    fc_r = fp[f : f + nr]
    f += nr
    pk1 = fp[f : f + npas]
    f += npas
    pk3 = fp[f : f + npas]
    if clear:
        for j in range(out.shape[0]):
            out[j] = 0.0
    for i in range(n):
        out[vl[i]] = ext[i]
    for k in range(ne):
        phi = x[rq[k]] - x[qe[k]]
        w = x[nq + rv[k]]
        tau = transmitted_torque_nb(cubic_torque_nb(phi, k1[k], k3[k]), w - x[nq + ve[k]], d_s[k])
        tau_out[k] = tau
        out[ve[k]] += tau
        out[rv[k]] = u[em[k]] - tau - smoothed_friction_nb(w, 0.0, fc_e[k], w_c)
    for k in range(nr):
        w = x[nq + vr[k]]
        out[vr[k]] += u[rm[k]] - smoothed_friction_nb(w, 0.0, fc_r[k], w_c)
    for k in range(npas):
        out[vp[k]] -= cubic_torque_nb(x[qp[k]], pk1[k], pk3[k])


@template_system("TransmissionForces_", __name__)
def TransmissionForces_(T):
    class Impl(LeafSystem_[T]):
        """Springs, spring damping and the Coulomb friction of the discrete plant
        (module docstring), for one robot or for a batch of K robots in one
        MultibodyPlant (one evaluation per step for all of them: ports
        ``external_torque_k`` and ``spring_torque_k``, k = 0..K-1, and
        state_and_torque = [x; u_0; ...; u_K-1])."""

        def _construct(self, configs, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._cfgs = cs = list(configs) if isinstance(configs, (list, tuple)) else [configs]
            self._cfg = cs[0]  # (one robot: the plant's side_config reads it)
            c = cs[0]
            K = len(cs)
            nx = c.nq + c.nv
            self._u_slices = []
            o = nx
            for ck in cs:
                self._u_slices.append(slice(o, o + ck.side.n_m))
                o += ck.side.n_m
            self._in_port = self.DeclareVectorInputPort("state_and_torque", BasicVector_[T](o))
            self._x_port = self.DeclareVectorInputPort("plant_state", BasicVector_[T](nx))
            suffix = (lambda k: "") if K == 1 else (lambda k: f"_{k}")
            self._ext_ports = [
                self.DeclareVectorInputPort(
                    f"external_torque{suffix(k)}", BasicVector_[T](ck.side.n)
                )
                for k, ck in enumerate(cs)
            ]
            self.DeclareVectorOutputPort("generalized_force", c.nv, self.CalcForce)
            for k, ck in enumerate(cs):
                self.DeclareVectorOutputPort(
                    f"spring_torque{suffix(k)}",
                    ck.side.n_e,
                    lambda context, output, k=k: self.CalcSpringTorque(context, output, k),
                    prerequisites_of_calc={self._x_port.ticket()},
                )
            self._taus = [np.zeros(ck.side.n_e) for ck in cs]
            self._fast = all(ck.fast is not None for ck in cs)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._cfgs, converter=converter)

        @property
        def configs(self) -> tuple:
            """Each robot's TransmissionConfig (its ``side`` the motor-side configuration)."""
            return tuple(self._cfgs)

        def _ext(self, context, k):
            p = self._ext_ports[k]
            return p.Eval(context) if p.HasValue(context) else None

        def CalcForce(self, context, output):
            c = self._cfg
            xu = self._in_port.Eval(context)
            x = xu[: c.nq + c.nv]
            if self._fast and xu.dtype == float:
                out = output.get_mutable_value()
                for k, ck in enumerate(self._cfgs):
                    ext = self._ext(context, k)
                    transmission_forces(
                        x,
                        xu[self._u_slices[k]],
                        ck.zero_ext if ext is None else ext,
                        out,
                        self._taus[k],
                        *ck.fast,
                        k == 0,
                    )
                return
            total = None
            for k, ck in enumerate(self._cfgs):
                f = self._generic(ck, x, xu[self._u_slices[k]], self._ext(context, k))
                total = f if total is None else total + f
            output.SetFromVector(total)

        def CalcSpringTorque(self, context, output, k=0):
            output.SetFromVector(self._spring(self._cfgs[k], self._x_port.Eval(context))[0])

        @staticmethod
        def _spring(c, x):
            """(tau_e, theta_dot) of one robot, any scalar type."""
            s = c.side
            q, v = x[: c.nq], x[c.nq :]
            th, thd = q[c.rotor_q], v[c.rotor_v]
            ql, vl = q[c.q_link[s.elastic]], v[c.v_link[s.elastic]]
            return s.transmitted_torques(th - ql, thd - vl), thd

        def _generic(self, c, x, u, ext):
            """One robot's generalized force on any scalar type (AutoDiffXd: Linearize)."""
            s = c.side
            zero = 0.0 * x[0]
            out = np.array([zero] * c.nv, dtype=x.dtype) if x.dtype == object else np.zeros(c.nv)
            q, v = x[: c.nq], x[c.nq :]
            if ext is not None:
                for i in range(s.n):
                    out[c.v_link[i]] = out[c.v_link[i]] + ext[i]
            if s.n_e:
                tau, thd = self._spring(c, x)
                g = smoothed_friction(thd, 0.0, s.fc_e, s.w_c)
                for k, i in enumerate(s.elastic):
                    out[c.v_link[i]] = out[c.v_link[i]] + tau[k]
                    out[c.rotor_v[k]] = u[s.elastic_in_measured[k]] - tau[k] - g[k]
            for k, i in enumerate(s.rigid):
                w = v[c.v_link[i]]
                g_r = smoothed_friction(w, 0.0, s.fc_r[k], s.w_c)
                out[c.v_link[i]] = out[c.v_link[i]] + u[s.rigid_in_measured[k]] - g_r
            if s.has_passive:
                yp = np.array([q[c.q_link[i]] for i in s.passive], dtype=x.dtype)
                tp = s.passive_torques(yp)
                for k, i in enumerate(s.passive):
                    out[c.v_link[i]] = out[c.v_link[i]] - tp[k]
            return out

    return Impl


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), TransmissionForces=TransmissionForces_)


# --- The same element from Drake's C++ parts (linear springs, revolute joints) ---


def linear_spring_constants(spring):
    """K (Nm/rad) of a spring whose torque is exactly K phi, else None."""
    c = spring.cubic_coefficients()
    return None if c is None or c[1] != 0.0 else float(c[0])


class PrimitiveTransmission:
    """The transmission of the discrete plant made of Drake C++ systems, used when
    every spring is linear and every rigid joint with Coulomb friction is revolute
    (:func:`primitives_apply`): per step no Python call at all. Here the rotors are
    not MultibodyPlant bodies (each body costs the plant's solver about 1 us per
    step); per robot:

    * the rotors: one discrete ``LinearSystem`` at the plant's period with state
      [theta; theta_dot], reading the transmission's input (:func:`rotor_step_matrices`):
      the step SAP takes for a decoupled body with implicit viscous damping,
      theta_dot+ = (theta_dot + h/B (u_e - tau_e - g)) / (1 + h beta_v / B),
      theta+ = theta + h theta_dot+ (springs and Coulomb term explicit, at t_k);
    * the smoothed Coulomb friction of the rotors, g = beta_c tanh(theta_dot / w_c),
      one ``SymbolicVectorSystem`` on the rotor state (absent without friction); on
      rigid joints a Drake ``DoorHinge`` force element of the MultibodyPlant (its
      dynamic-friction term is exactly -k_df tanh(w / motion_threshold); spring,
      static friction, viscous friction and catch set to 0);
    * the links' generalized force F [q; v; theta; theta_dot; u; tau_ext] and
      spring_torque = S [q; v; theta; theta_dot], one ``MatrixGain`` each; each
      external_torque input enters through a ``PassThrough`` whose default is zero
      (unconnected: tau_ext = 0, as the Python element).

    The same numbers as :class:`TransmissionForces` with rotor bodies (tested); this
    object holds the configurations (``configs``, read by the plant handles; their
    rotor indices are empty), the gains, the rotor systems and the spring_torque
    ports."""

    def __init__(self, cfgs, gains, spring_ports, rotor_systems=()):
        self._cfgs = list(cfgs)
        self.gains = list(gains)  # each robot's link-force MatrixGain
        self.spring_ports = list(spring_ports)  # each robot's spring_torque output
        self.rotor_systems = list(rotor_systems)  # each robot's rotor LinearSystem or None

    @property
    def configs(self) -> tuple:
        """Each robot's TransmissionConfig (its ``side`` the motor-side configuration)."""
        return tuple(self._cfgs)


def rotor_step_matrices(side, q_local, v_local, h: float):
    """Matrices of :class:`PrimitiveTransmission` for one robot, in its own
    coordinates: ``q_local[i]``, ``v_local[i]`` are joint i's (layout order) index in
    the robot's link state [q; v]. Every joint has one position and one velocity
    (revolute or prismatic, as :func:`ej_drake.robot.load.add_robot` allows). With
    s = [q; v; theta; theta_dot] (the robot's sensed vector) and the transmission's
    input w = [s; u; tau_ext; g] (g the rotors' Coulomb torques) returns

    * F (n x len(w)): the links' generalized force F w (module docstring's table
      without the Coulomb terms, which are g on the rotors and DoorHinges on rigid
      joints; tau_ext robot-local);
    * S (n_e x len(s)): tau_e = S s;
    * A (2 n_e x 2 n_e), B (2 n_e x len(w)): the rotors' step x+ = A x + B w with
      x = [theta; theta_dot] (class docstring; B has no theta, theta_dot or tau_ext
      columns).

    Without Coulomb friction on the rotors, the plant drops w's last n_e columns.
    """
    n, n_e, n_m = side.n, side.n_e, side.n_m
    if sorted(q_local) != list(range(n)) or sorted(v_local) != list(range(n)):
        raise ValueError(
            f"rotor_step_matrices: the robot's link state must be its n = {n} "
            f"joints' positions and velocities, got indices {list(q_local)}, "
            f"{list(v_local)}"
        )
    T0 = 2 * n  # theta's first column
    U0 = T0 + 2 * n_e
    E0 = U0 + n_m
    G0 = E0 + n
    F = np.zeros((n, G0 + n_e))
    S = np.zeros((n_e, U0))
    A = np.eye(2 * n_e)
    B = np.zeros((2 * n_e, G0 + n_e))
    for k, i in enumerate(side.elastic):
        K = linear_spring_constants(side.springs[k])
        D = float(side.d_s[k])
        qi, vi = q_local[i], n + v_local[i]
        S[k, T0 + k] += K
        S[k, qi] -= K
        S[k, T0 + n_e + k] += D
        S[k, vi] -= D
        F[v_local[i], :U0] += S[k]
        a = 1.0 / (1.0 + h * float(side.fv_e[k]) / float(side.B[k]))
        c = a * h / float(side.B[k])
        r = n_e + k  # theta_dot_k's row: a (theta_dot + h/B (u - tau_e - g))
        A[r, r] = a - c * D
        A[r, k] = -c * K
        B[r, qi] = c * K
        B[r, vi] = c * D
        B[r, U0 + side.elastic_in_measured[k]] = c
        B[r, G0 + k] = -c
        A[k] = h * A[r]  # theta_k's row: theta + h theta_dot+
        A[k, k] += 1.0
        B[k] = h * B[r]
    for k, i in enumerate(side.rigid):
        F[v_local[i], U0 + side.rigid_in_measured[k]] += 1.0
    for k, i in enumerate(side.passive):
        F[v_local[i], q_local[i]] -= linear_spring_constants(side.passive_springs[k])
    for i in range(n):
        F[v_local[i], E0 + i] += 1.0
    return F, S, A, B


def primitives_apply(robot_joints_list, specs_list, springs_of) -> bool:
    """True if every copy's springs are linear and every rigid joint carrying
    Coulomb friction is a RevoluteJoint (DoorHinge's; the rotors' friction is a
    SymbolicVectorSystem of any joint type)."""
    from pydrake.multibody.tree import RevoluteJoint

    from ej_drake.robot.spec import Elastic, PassiveElastic, Rigid

    for robot_joints, specs in zip(robot_joints_list, specs_list):
        for name, joint in robot_joints.items():
            js = specs[name]
            if isinstance(js, (Elastic, PassiveElastic)):
                if linear_spring_constants(springs_of(js)) is None:
                    return False
            if isinstance(js, Rigid) and float(js.motor_coulomb) != 0.0:
                if not isinstance(joint, RevoluteJoint):
                    return False
    return True


def add_coulomb_hinge(plant, joint, coulomb: float, w_c: float):
    """A DoorHinge on ``joint`` whose torque is -coulomb tanh(w / w_c) (nothing for 0)."""
    from pydrake.multibody.tree import DoorHinge, DoorHingeConfig

    if coulomb == 0.0:
        return None
    cfg = DoorHingeConfig(
        spring_zero_angle_rad=0.0,
        spring_constant=0.0,
        dynamic_friction_torque=float(coulomb),
        static_friction_torque=0.0,
        viscous_friction=0.0,
        catch_width=1.0,
        catch_torque=0.0,
        motion_threshold=float(w_c),
    )
    return plant.AddForceElement(DoorHinge(joint, cfg))
