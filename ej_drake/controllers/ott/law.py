"""Ott, Albu-Schaeffer, Hirzinger (IROS 2006): Cartesian compliance for an arm on
an unmeasured flexible base.

The robot is Ott (1): arm joints theta (n, rigid, measured and actuated) on a
flexible base x_b (m, the robot's ``!PassiveElastic`` joints: unactuated,
unmeasured, linear springs K_b). The controller reads only theta, theta_dot and
computes

    x_b-bar(theta): k steps of x_{k+1} = T(x_k, theta), x_0 = 0          Ott (9)
    T(x_b, theta) = K_b^-1 (-g_b(x_b, theta) + J_b^T K_d e(x_b, theta))    Ott (8)
    tau   = tau_g + tau_c + tau_d                                          Ott (10)
    tau_g = g_m(x_b-bar, theta)                                            Ott (11)
    tau_c = -J_m^T(x_b-bar, theta) K_d e(x_b-bar, theta)                   Ott (12)
    tau_d = -D(theta) theta_dot,  D = J_m^T D_d J_m  (at x_b-bar)          Ott (13)-(14)

with e = f(x_b, theta) - f_0 the task error of a chosen frame and
J_b = de/dx_b, J_m = de/dtheta. ``reference: true`` gives the paper's
reference controller (x_b-bar = 0: the base flexibility is ignored).

Task coordinates (``task``):

* ``planar`` (robots whose joint axes are all parallel, normal n): f = (u1 . p,
  u2 . p, phi) with p the frame origin in the world, (u1, u2, n) a right-handed
  basis (u1 = world x projected onto the plane, u2 = n x u1) and phi the angle
  of the frame's in-plane axis, counter-clockwise about n. The angle error is
  wrapped to (-pi, pi]. For ``flexible_base_arm`` (n = -y): (x, z, angle).
* ``spatial``: e = (p - p_0, r), r = log(R_0^T R_WE) the rotation vector of the
  orientation error (a genuine potential V_c = 1/2 e^T K_d e for any K_d; its
  Jacobian uses the inverse left Jacobian of SO(3), exact away from abs(r) = pi).
  The set point's rotation is given as a rotation vector r_0 (R_0 = exp(r_0)).

Set point (documented choice): f_0(t) = ``set_point`` + d(t), where d(t) is the
first n_task entries of the contract's ``desired`` port read as a task-space
displacement (m, rad). A ``FilteredStep`` trajectory from 0 to (0.5, 0, 0) is
then Ott's filtered 0.5 m move along x; ``Hold`` at zeros keeps f_0 =
``set_point``. ``set_point: []`` is the frame's pose at the model's default
configuration (base at rest). The remaining entries of ``desired`` (velocities,
...) are not used: Ott's damping (13) acts on theta_dot alone.

Gravity g = dV_g/dq comes from the dynamics core (:func:`ej_drake.dynamics.gravity`),
kinematics and Jacobians from the controller model's MultibodyPlant
(``plant.ToAutoDiffXd()`` once for the AutoDiffXd system).

.. pydrake_system::

    name: OttComplianceController
    input_ports:
    - measured_state
    - desired
    output_ports:
    - motor_torque
    - base_estimate
    - task_error

Sizes: measured_state 2 n (rad, rad/s); desired 5 n (only the first n_task
entries are used, m and rad); motor_torque n (Nm); base_estimate m (x_b-bar, rad
or m); task_error n_task, e(x_b-bar(theta), theta) (m, rad). All outputs are
direct-feedthrough functions of measured_state and desired.
"""

# No "from __future__ import annotations": pydrake's typed YAML loader reads the
# dataclass field types at run time.

import dataclasses
import math
from typing import List

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.tree import JacobianWrtVariable, PrismaticJoint, RevoluteJoint
from pydrake.systems.framework import BasicVector_, LeafSystem_

from ej_drake.controllers.base import declare_contract_ports, read_only
from ej_drake.dynamics import gravity
from ej_drake.errors import ScenarioError
from ej_drake.scalars import float_classes, template_system

__all__ = [
    "OttCompliance",
    "OttTask",
    "OttComplianceController",  # noqa: F822 (made on first use: __getattr__)
    "OttComplianceController_",
    "build_ott",
]


@dataclasses.dataclass
class OttCompliance:
    """Scenario entry of Ott's flexible-base Cartesian compliance controller."""

    # Name of the controlled frame of the robot model (Ott Sec. IV: tip of link 3).
    frame: str = "ee"
    # Task coordinates: "auto" (planar if all joint axes are parallel, else
    # spatial), "planar" (2 in-plane positions + angle) or "spatial" (position +
    # rotation vector, 6).
    task: str = "auto"
    # Desired Cartesian stiffness K_d (diagonal), n_task entries or one for all:
    # N/m for positions, Nm/rad for angles. Ott Sec. IV: (100, 100, 50).
    stiffness: List[float] = dataclasses.field(default_factory=lambda: [100.0, 100.0, 50.0])
    # Desired Cartesian damping D_d (diagonal): Ns/m, Nms/rad. Ott Sec. IV: (20, 20, 10).
    damping: List[float] = dataclasses.field(default_factory=lambda: [20.0, 20.0, 10.0])
    # Virtual equilibrium f_0 (task coordinates, m and rad) to which the desired
    # port's first n_task entries are added; empty = the frame's pose at the
    # model's default configuration with the base at rest.
    set_point: List[float] = dataclasses.field(default_factory=list)
    # Number k of iteration steps Ott (9) for x_b-bar, from x_0 = 0 (Ott: 3 and 5).
    iterations: int = 3
    # > 0: stop early once the step ||x_{k+1} - x_k||_K < tolerance (sqrt(J));
    # ``iterations`` is then the maximum number of steps.
    tolerance: float = 0.0
    # True: Ott's reference controller, x_b-bar = 0 (base flexibility ignored).
    reference: bool = False
    # Build the controller even if the sampled Assumptions 1-2 do not guarantee
    # that T (8) is a contraction.
    override_assumptions: bool = False
    # Number of sampled configurations for the Assumption 1-2 check.
    assumption_samples: int = 256


def _wrap(a):
    """Angle a wrapped to (-pi, pi] by subtracting a constant multiple of 2 pi
    (keeps derivatives)."""
    v = a.value() if isinstance(a, AutoDiffXd) else float(a)
    return a - 2.0 * math.pi * math.floor((v + math.pi) / (2.0 * math.pi))


def _skew(r):
    z = 0.0 * r[0]
    return np.array([[z, -r[2], r[1]], [r[2], z, -r[0]], [-r[1], r[0], z]], dtype=r.dtype)


def _val(x) -> float:
    return x.value() if isinstance(x, AutoDiffXd) else float(x)


def rotation_log(R):
    """Rotation vector r (3,) with exp([r]x) = R (abs(r) < pi), any scalar type."""
    s = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]], dtype=R.dtype)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    s2 = s @ s
    if _val(s2) < 1e-16 and _val(c) > 0:
        return (1.0 + s2 / 6.0) * s
    sn = np.sqrt(s2)
    th = np.arctan2(sn, c)
    return (th / sn) * s


def inverse_left_jacobian(r):
    """J_l^-1(r) of SO(3): r_dot = J_l^-1(r) omega for exp([r]x) with spatial
    angular velocity omega (exact for abs(r) < pi)."""
    S = _skew(r)
    t2 = r @ r
    if _val(t2) < 1e-8:
        beta = 1.0 / 12.0 + t2 / 720.0
    else:
        t = np.sqrt(t2)
        beta = 1.0 / t2 - (1.0 + np.cos(t)) / (2.0 * t * np.sin(t))
    return np.eye(3) - 0.5 * S + beta * (S @ S)


def rotation_exp(r) -> np.ndarray:
    """exp([r]x) for a float rotation vector r (3,)."""
    r = np.asarray(r, float)
    t = np.linalg.norm(r)
    S = _skew(r)
    if t < 1e-12:
        return np.eye(3) + S
    return np.eye(3) + math.sin(t) / t * S + (1 - math.cos(t)) / t**2 * (S @ S)


class OttTask:
    """Task coordinates, Jacobians and gravity of a controller model, for one scalar.

    ``OttTask(model, frame, task, plant)`` uses ``plant`` (the model's float
    plant or its AutoDiffXd conversion). :meth:`evaluate` returns, at robot
    coordinates q (n, robot-local) and set point f_0 (n_task), the error e
    (n_task, m and rad), its Jacobian de/dq (n_task x n) and g(q) (n, Nm).
    Attributes: ``mode`` ("planar" | "spatial"), ``n_task``, ``passive`` and
    ``measured`` (index arrays of the layout), ``K_b`` (m x m, Nm/rad or N/m).
    """

    def __init__(self, model, frame: str, task: str = "auto", plant=None):
        self.model = model
        lay = model.layout
        self.plant = model.plant if plant is None else plant
        fplant = model.plant
        if not np.array_equal(lay.v_start, np.arange(lay.n)) or not np.array_equal(
            lay.q_start, np.arange(lay.n)
        ):
            raise ValueError(
                f"OttCompliance: robot '{model.robot.name}' has a joint order that differs "
                "from its MultibodyPlant's (q, v); only simple 1-DoF joints are supported"
            )
        if lay.n_elastic:
            raise ValueError(
                f"OttCompliance: robot '{model.robot.name}' has elastic joints "
                f"{[lay.names[i] for i in lay.elastic]}; Ott's controller assumes rigid arm "
                "joints (Ott Sec. I: 'the joints of the robot are assumed non-elastic')"
            )
        self.passive = np.asarray(lay.passive, int)
        self.measured = np.asarray(lay.measured, int)
        stiff = []
        for i in self.passive:
            spring = lay.specs[i].spring
            if type(spring).__name__ != "Linear":
                raise ValueError(
                    f"OttCompliance: base joint '{lay.names[i]}' has a "
                    f"{type(spring).__name__} spring; Ott (1) needs a linear base stiffness K_b"
                )
            stiff.append(float(spring.stiffness))
        self.K_b = np.diag(stiff) if stiff else np.zeros((0, 0))
        self.K_b_inv = np.diag(1.0 / np.asarray(stiff)) if stiff else np.zeros((0, 0))
        # R with K_b = R^T R (diagonal here), for the K_b-norms of Ott Sec. II-A.
        self.R = np.diag(np.sqrt(stiff)) if stiff else np.zeros((0, 0))
        if not fplant.HasFrameNamed(frame):
            raise ScenarioError(
                f"'{frame}' is not a frame of robot '{model.robot.name}'",
                key="frame",
                allowed="a body or frame of the model",
            )
        self.frame_name = frame
        self._frame = self.plant.GetFrameByName(frame)
        self._world = self.plant.world_frame()
        self._context = self.plant.CreateDefaultContext()
        self.mode, self.normal, self.u1, self.u2, self.axis = self._choose_task(task)
        self.n_task = 3 if self.mode == "planar" else 6
        self.default_set_point = self._default_set_point()

    # -- task definition ------------------------------------------------------
    def _choose_task(self, task):
        fplant = self.model.plant
        ctx = fplant.CreateDefaultContext()
        axes = []
        for j in fplant.GetJointIndices():
            joint = fplant.get_joint(j)
            if joint.num_velocities() == 0:
                continue
            R_WF = (
                fplant.CalcRelativeTransform(ctx, fplant.world_frame(), joint.frame_on_parent())
                .rotation()
                .matrix()
            )
            if isinstance(joint, RevoluteJoint):
                axes.append(("r", R_WF @ joint.revolute_axis()))
            elif isinstance(joint, PrismaticJoint):
                axes.append(("p", R_WF @ joint.translation_axis()))
        rev = [a for k, a in axes if k == "r"]
        planar_ok = (
            bool(rev)
            and all(abs(abs(a @ rev[0]) - 1.0) < 1e-9 for a in rev)
            and all(abs(a @ rev[0]) < 1e-9 for k, a in axes if k == "p")
        )
        if task not in ("auto", "planar", "spatial"):
            raise ScenarioError(f"got '{task}'", key="task", allowed="auto, planar or spatial")
        if task == "planar" and not planar_ok:
            raise ScenarioError(
                f"robot '{self.model.robot.name}' is not planar (its joint axes are not all "
                "parallel)",
                key="task",
                allowed="spatial or auto",
            )
        mode = "planar" if (task == "planar" or (task == "auto" and planar_ok)) else "spatial"
        if mode == "spatial":
            return mode, None, None, None, None
        n = rev[0] / np.linalg.norm(rev[0])
        ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u1 = ref - (ref @ n) * n
        u1 /= np.linalg.norm(u1)
        u2 = np.cross(n, u1)
        R_WE = (
            fplant.CalcRelativeTransform(
                ctx, fplant.world_frame(), fplant.GetFrameByName(self.frame_name)
            )
            .rotation()
            .matrix()
        )
        # The frame axis most perpendicular to n defines the angle.
        k = int(np.argmin([abs(R_WE[:, i] @ n) for i in range(3)]))
        axis = np.zeros(3)
        axis[k] = 1.0
        return mode, n, u1, u2, axis

    def _default_set_point(self) -> np.ndarray:
        fplant = self.model.plant
        ctx = fplant.CreateDefaultContext()
        q = fplant.GetPositions(ctx).copy()
        q[self.passive] = 0.0
        return self.pose(q)

    def pose(self, q) -> np.ndarray:
        """f(q) (n_task, float): the frame's task coordinates at float q; spatial:
        (p, rotation vector of R_WE)."""
        fplant = self.model.plant
        ctx = fplant.CreateDefaultContext()
        fplant.SetPositions(ctx, np.asarray(q, float))
        X = fplant.CalcRelativeTransform(
            ctx, fplant.world_frame(), fplant.GetFrameByName(self.frame_name)
        )
        p, R = X.translation(), X.rotation().matrix()
        if self.mode == "planar":
            a = R @ self.axis
            return np.array([self.u1 @ p, self.u2 @ p, math.atan2(a @ self.u2, a @ self.u1)])
        return np.concatenate([p, rotation_log(R)])

    # -- evaluation -----------------------------------------------------------
    def evaluate(self, q, f0):
        """(e, J, g) at robot q (n) and set point f0 (n_task); see class docstring."""
        plant, ctx = self.plant, self._context
        plant.SetPositions(ctx, q)
        X = plant.CalcRelativeTransform(ctx, self._world, self._frame)
        p, R = X.translation(), X.rotation().matrix()
        Jsv = plant.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, self._frame, np.zeros(3), self._world, self._world
        )
        Jw, Jv = Jsv[:3], Jsv[3:]
        if self.mode == "planar":
            a = R @ self.axis
            phi = np.arctan2(a @ self.u2, a @ self.u1)
            e = np.array(
                [self.u1 @ p - f0[0], self.u2 @ p - f0[1], _wrap(phi - f0[2])], dtype=p.dtype
            )
            J = np.vstack([self.u1 @ Jv, self.u2 @ Jv, self.normal @ Jw])
        else:
            R0 = rotation_exp(np.array([_val(x) for x in f0[3:6]]))
            r = rotation_log(R0.T @ R)
            e = np.concatenate([p - f0[:3], r])
            J = np.vstack([Jv, inverse_left_jacobian(r) @ (R0.T @ Jw)])
        g = gravity(self.model.tree, q)
        return e, J, g

    def assemble(self, x_b, theta):
        """Robot q (n) from base coordinates x_b (m) and arm joints theta (n_m)."""
        dtype = object if (theta.dtype == object or np.asarray(x_b).dtype == object) else float
        q = np.zeros(self.model.layout.n, dtype=dtype)
        if dtype is object:
            q = q * AutoDiffXd(0.0)
        q[self.passive] = x_b
        q[self.measured] = theta
        return q

    def T_map(self, x_b, theta, f0, K_d):
        """Ott (8): T(x_b, theta) = K_b^-1 (-g_b + J_b^T K_d e) (m)."""
        e, J, g = self.evaluate(self.assemble(x_b, theta), f0)
        ip = self.passive
        return self.K_b_inv @ (-g[ip] + J[:, ip].T @ (K_d * e))

    def k_norm(self, v) -> float:
        """||v||_K = (v^T K_b v)^(1/2) (float value)."""
        v = np.array([_val(x) for x in np.atleast_1d(v)])
        return float(np.sqrt(v @ self.K_b @ v)) if v.size else 0.0

    def base_estimate(self, theta, f0, K_d, iterations: int, tolerance: float = 0.0):
        """x_b-bar(theta) (m): ``iterations`` steps of Ott (9) from x_0 = 0, stopping
        early once ||x_{k+1} - x_k||_K < tolerance (if tolerance > 0)."""
        m = len(self.passive)
        x = np.zeros(m, dtype=theta.dtype)
        if theta.dtype == object:
            x = x * AutoDiffXd(0.0)
        for _ in range(int(iterations)):
            x_new = self.T_map(x, theta, f0, K_d)
            done = tolerance > 0 and self.k_norm(x_new - x) < tolerance
            x = x_new
            if done:
                break
        return x

    def torque(self, x_b, theta, theta_dot, f0, K_d, D_d):
        """Ott (10)-(14) at base estimate x_b: (tau (n_m), e (n_task))."""
        e, J, g = self.evaluate(self.assemble(x_b, theta), f0)
        Jm = J[:, self.measured]
        tau = g[self.measured] - Jm.T @ (K_d * e) - Jm.T @ (D_d * (Jm @ theta_dot))
        return tau, e


@template_system("OttComplianceController_", __name__)
def OttComplianceController_(T):
    class Impl(LeafSystem_[T]):
        """Ott (10)-(14) on the port contract (module docstring).

        Args:
            model: the ControllerModel (rigid arm joints, linear passive base).
            config: an :class:`OttCompliance`.
            assumptions: a precomputed AssumptionReport (copies reuse it);
                None = check Ott Assumptions 1-2 now (unless reference or
                override_assumptions).
        """

        def _construct(self, model, config, assumptions=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._model = model
            self._config = config
            plant = model.plant if T is float else model.plant.ToAutoDiffXd()
            self._task = task = OttTask(model, config.frame, config.task, plant)
            n_task = task.n_task
            if n_task > model.n_measured:
                raise ValueError(
                    f"OttCompliance: {n_task} task coordinates ({task.mode}) but robot "
                    f"'{model.robot.name}' has {model.n_measured} arm joints (Ott needs r <= n)"
                )
            # K_d, D_d positive definite (diagonal, every entry > 0).
            self._K_d = model.check_gain(
                "stiffness", config.stiffness, n_task, low=0.0, strict=True
            )
            self._D_d = model.check_gain("damping", config.damping, n_task, low=0.0, strict=True)
            if config.iterations < 0 or (
                config.iterations == 0 and not config.reference and len(task.passive)
            ):
                raise ScenarioError(
                    f"got {config.iterations}",
                    key="iterations",
                    allowed=">= 1 steps of Ott (9), or reference: true for x_b-bar = 0",
                )
            if not (np.isfinite(config.tolerance) and config.tolerance >= 0):
                raise ScenarioError(
                    f"got {config.tolerance!r}", key="tolerance", allowed="finite and >= 0"
                )
            if config.set_point:
                sp = np.asarray(config.set_point, float)
                if sp.shape != (n_task,) or not np.all(np.isfinite(sp)):
                    raise ScenarioError(
                        f"{sp.size} entries; the {task.mode} task of frame '{config.frame}' "
                        f"has {n_task}",
                        key="set_point",
                        allowed=f"{n_task} finite numbers",
                    )
                self._set_point = sp
            else:
                self._set_point = task.default_set_point.copy()
            if assumptions is None and not config.reference and len(task.passive):
                from ej_drake.controllers.ott.assumptions import check_assumptions

                assumptions = check_assumptions(
                    OttTask(model, config.frame, config.task, model.plant.ToAutoDiffXd()),
                    self._K_d,
                    samples=config.assumption_samples,
                )
                if not assumptions.holds and not config.override_assumptions:
                    from ej_drake.controllers.ott.assumptions import AssumptionError

                    raise AssumptionError(assumptions.message(model.robot.name), report=assumptions)
            self.assumptions = assumptions
            declare_contract_ports(self, T, model, self.CalcMotorTorque)
            self.DeclareVectorOutputPort(
                "base_estimate", BasicVector_[T](len(task.passive)), self.CalcBaseEstimate
            )
            self.DeclareVectorOutputPort("task_error", BasicVector_[T](n_task), self.CalcTaskError)

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, other._model, other._config, other.assumptions, converter=converter
            )

        # -- helpers ------------------------------------------------------------
        @property
        def task(self) -> OttTask:
            return self._task

        @property
        def set_point(self) -> np.ndarray:
            return self._set_point.copy()

        @property
        def model(self):
            """The ControllerModel the law is computed with (not the simulated plant)."""
            return self._model

        @property
        def config(self) -> OttCompliance:
            """The OttCompliance scenario entry the controller was built from."""
            return self._config

        @property
        def K_d(self) -> np.ndarray:
            """Task stiffness K_d of Ott (12), the diagonal (n_task,), N/m and Nm/rad per
            task coordinate (a read-only view)."""
            return read_only(self._K_d)

        @property
        def D_d(self) -> np.ndarray:
            """Task damping D_d of Ott (13)-(14), the diagonal (n_task,), Ns/m and
            Nms/rad per task coordinate (a read-only view)."""
            return read_only(self._D_d)

        def _inputs(self, context):
            m = self._model
            x = self._measured_port.Eval(context)
            theta, _, theta_dot, _ = m.split_measured(x)
            d = self._desired_port.Eval(context)
            f0 = self._set_point + d[: self._task.n_task]
            return theta, theta_dot, f0

        def _estimate(self, theta, f0):
            c, task = self._config, self._task
            if c.reference or not len(task.passive):
                return np.zeros(len(task.passive)) + 0.0 * theta[: len(task.passive)]
            return task.base_estimate(theta, f0, self._K_d, c.iterations, c.tolerance)

        # -- outputs ------------------------------------------------------------
        def CalcMotorTorque(self, context, output):
            theta, theta_dot, f0 = self._inputs(context)
            x_bar = self._estimate(theta, f0)
            tau, _ = self._task.torque(x_bar, theta, theta_dot, f0, self._K_d, self._D_d)
            output.SetFromVector(tau)

        def CalcBaseEstimate(self, context, output):
            theta, _, f0 = self._inputs(context)
            output.SetFromVector(self._estimate(theta, f0))

        def CalcTaskError(self, context, output):
            theta, _, f0 = self._inputs(context)
            x_bar = self._estimate(theta, f0)
            e, _, _ = self._task.evaluate(self._task.assemble(x_bar, theta), f0)
            output.SetFromVector(e)

    return Impl


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), OttComplianceController=OttComplianceController_)


def build_ott(spec: OttCompliance, model):
    """Ott's controller system from its scenario entry (checks Assumptions 1-2)."""
    return OttComplianceController_[None](model, spec)
