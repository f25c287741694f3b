"""Kinematic tree read from a finalized pydrake MultibodyPlant.

The tree is the only model data the dynamics core uses. It is read once from a
``MultibodyPlant_[float]`` and stored as flat numpy arrays so that the compiled
(numba) kernels receive a handful of arrays per call.

Conventions
-----------
* One tree node per 1-dof joint (revolute or prismatic); node ``i`` is the
  joint whose generalized velocity index in Drake is ``i`` (Drake's v order).
  ``nq == nv == n``.
* Bodies welded (``WeldJoint``) to a mobilized body are merged into it (their
  spatial inertias are added); bodies welded to the world are part of the
  world and carry no dynamics.
* Node frame ``B_i`` = the joint's child frame ``M`` (Drake's ``Jc``),
  rotated by a constant rotation ``R0`` that maps ``z`` onto the joint axis.
  With the parent-side frame ``F`` rotated by the same ``R0``, the joint motion
  is a rotation about ``z`` (revolute) or a translation along ``z``
  (prismatic): ``X_FM(q) = Rz(q)`` or ``Tz(q)``. The motion subspace is then
  ``S = e_z`` (angular) or ``e_z`` (linear) in Featherstone's ``[w; v]``
  ordering.
* Tree transform of node ``i``: the constant Pluecker transform from the
  parent node frame (or the world frame) to ``F_i``; stored as ``E`` (3x3,
  maps parent coordinates to ``F`` coordinates, ``E = R_PF^T``) and ``r``
  (``p_PoFo`` in parent coordinates).
* Spatial inertia of node ``i`` about ``B_i``'s origin, expressed in ``B_i``:
  mass ``m`` [kg], first moment ``h = m p_BoBcm`` [kg m], rotational inertia
  about the origin ``Io`` [kg m^2].

Flat layout (``fdata``, shape (n, NF), float64), one row per node::

    0:9    E (row major)          9:12  r [m]
    12     m [kg]                 13:16 h [kg m]
    16:22  Io: xx yy zz xy xz yz [kg m^2]
    22     joint damping d [N m s/rad or N s/m] (link side, force -d v)
    23     reflected rotor inertia Ir [kg m^2 or kg] (added to diag(M))

``idata`` (shape (n, 2), int64): parent node (-1 = world) and joint type
(0 revolute, 1 prismatic).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

NF = 24
REVOLUTE = 0
PRISMATIC = 1
#: Highest time-derivative order the compiled kernels' workspace holds.
MAX_COMPILED_ORDER = 3
_NSLOT = 9
_NSW = 5


@dataclass(eq=False)
class KinematicTree:
    """Rigid-body model of a tree of revolute/prismatic joints (see module doc).

    Attributes are read-only by convention. ``work``/``sw``/``mwork`` are
    scratch space of the compiled kernels (not thread safe: use one tree per
    thread).
    """

    n: int
    joint_names: list
    joint_types: list
    parent: np.ndarray  # (n,) int64, -1 = world
    jtype: np.ndarray  # (n,) int64
    E: np.ndarray  # (n, 3, 3)
    r: np.ndarray  # (n, 3)
    mass: np.ndarray  # (n,)
    h: np.ndarray  # (n, 3)
    Io: np.ndarray  # (n, 3, 3)
    damping: np.ndarray  # (n,)
    reflected_inertia: np.ndarray  # (n,)
    gravity_vector: np.ndarray  # (3,) in world [m/s^2]
    idata: np.ndarray = field(repr=False, default=None)
    fdata: np.ndarray = field(repr=False, default=None)
    work: np.ndarray = field(repr=False, default=None)
    sw: np.ndarray = field(repr=False, default=None)
    xm: np.ndarray = field(repr=False, default=None)
    ic: np.ndarray = field(repr=False, default=None)
    mm: np.ndarray = field(repr=False, default=None)
    lm: np.ndarray = field(repr=False, default=None)
    tauc: np.ndarray = field(repr=False, default=None)
    fbuf: np.ndarray = field(repr=False, default=None)
    flayout: np.ndarray = field(repr=False, default=None)

    def __post_init__(self):
        n = self.n
        self.idata = np.zeros((n, 2), dtype=np.int64)
        self.idata[:, 0] = self.parent
        self.idata[:, 1] = self.jtype
        fd = np.zeros((n, NF))
        fd[:, 0:9] = self.E.reshape(n, 9)
        fd[:, 9:12] = self.r
        fd[:, 12] = self.mass
        fd[:, 13:16] = self.h
        Io = self.Io
        fd[:, 16] = Io[:, 0, 0]
        fd[:, 17] = Io[:, 1, 1]
        fd[:, 18] = Io[:, 2, 2]
        fd[:, 19] = Io[:, 0, 1]
        fd[:, 20] = Io[:, 0, 2]
        fd[:, 21] = Io[:, 1, 2]
        fd[:, 22] = self.damping
        fd[:, 23] = self.reflected_inertia
        self.fdata = fd
        p = MAX_COMPILED_ORDER + 1
        self.work = np.zeros((_NSLOT, p, max(n, 1), 6))
        self.sw = np.zeros((_NSW, p, max(n, 1)))
        self.xm = np.zeros((n, 6, 6))  # node transforms X_i(q)
        self.ic = np.zeros((n, 6, 6))  # composite inertias
        self.mm = np.zeros((n, n))  # mass matrix
        self.lm = np.zeros((n, n))  # its Cholesky factor
        self.tauc = np.zeros((p, max(n, 1)))  # normalized output coefficients
        self.gravity_vector = np.asarray(self.gravity_vector, dtype=float).copy()
        # Every float array above as a view of one buffer (fbuf, with the offsets in
        # flayout), so that a fused kernel takes the whole tree in two arguments
        # (numba's dispatch costs about 60 ns per argument; tree_views rebuilds them).
        names = ("fdata", "gravity_vector", "work", "sw", "xm", "ic", "mm", "lm", "tauc")
        arrays = [getattr(self, k) for k in names]
        self.fbuf = np.empty(sum(a.size for a in arrays))
        offsets, o = [], 0
        for k, a in zip(names, arrays):
            view = self.fbuf[o : o + a.size].reshape(a.shape)
            view[...] = a
            setattr(self, k, view)
            offsets.append(o)
            o += a.size
        self.flayout = np.array([n, p, max(n, 1)] + offsets + [o], dtype=np.int64)
        for i in range(n):
            if self.parent[i] >= i:
                raise ValueError(
                    f"joint {self.joint_names[i]!r}: parent node {self.parent[i]} does not "
                    "precede it in Drake's velocity order (unexpected tree numbering)"
                )

    @property
    def S(self) -> np.ndarray:
        """Motion subspace of each node in its own frame, shape (n, 6), [w; v]."""
        S = np.zeros((self.n, 6))
        for i in range(self.n):
            S[i, 2 if self.jtype[i] == REVOLUTE else 5] = 1.0
        return S


def _rotation_z_to(a: np.ndarray) -> np.ndarray:
    """A rotation matrix R with R @ e_z = a (a unit vector)."""
    a = np.asarray(a, dtype=float)
    a = a / np.linalg.norm(a)
    # pick a helper vector not parallel to a
    t = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(t, a)
    x /= np.linalg.norm(x)
    y = np.cross(a, x)
    return np.column_stack([x, y, a])


def _pose(X):
    """(R, p) numpy arrays of a pydrake RigidTransform."""
    return np.array(X.rotation().matrix()), np.array(X.translation())


def _inertia_in(M_BBo_B, R_AB: np.ndarray, p_AoBo_A: np.ndarray):
    """(m, h, Io) of a body's spatial inertia about Ao expressed in A.

    M_BBo_B: pydrake SpatialInertia of body B about Bo expressed in B.
    R_AB, p_AoBo_A: pose of B in A.
    """
    m = float(M_BBo_B.get_mass())
    p_BoBcm_B = np.array(M_BBo_B.get_com())
    I_BBo_B = np.array(M_BBo_B.CalcRotationalInertia().CopyToFullMatrix3())
    # central inertia
    c = p_BoBcm_B
    I_cm_B = I_BBo_B - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    I_cm_A = R_AB @ I_cm_B @ R_AB.T
    c_A = p_AoBo_A + R_AB @ c
    Io = I_cm_A + m * (np.dot(c_A, c_A) * np.eye(3) - np.outer(c_A, c_A))
    return m, m * c_A, Io


def build_tree(plant, context=None) -> KinematicTree:
    """Read the kinematic tree of a finalized ``MultibodyPlant_[float]``.

    Args:
      plant: finalized pydrake ``MultibodyPlant`` (float).
      context: optional plant context; when given, spatial inertias are taken
        from it (``CalcSpatialInertiaInBodyFrame``), else the defaults.

    Returns:
      KinematicTree with n = plant.num_velocities() nodes in Drake's v order.

    Raises:
      ValueError: a joint that is neither revolute, prismatic nor weld (the
        message names the joint and its type), nq != nv, or gravity disabled
        for only some model instances.

    Joint damping and reflected inertias are the defaults
    (``default_damping_vector``, ``default_reflected_inertia``), also when a
    context is given.
    """
    from pydrake.multibody.tree import JointIndex

    if not plant.is_finalized():
        raise ValueError("build_tree needs a finalized MultibodyPlant")
    joints = [plant.get_joint(JointIndex(k)) for k in range(plant.num_joints())]
    child_joint = {}
    for j in joints:
        tn = j.type_name()
        if tn not in ("revolute", "prismatic", "weld"):
            raise ValueError(
                f"unsupported joint {j.name()!r} of type {tn!r} "
                f"(class {type(j).__name__}): the dynamics core handles revolute, "
                "prismatic and weld joints only"
            )
        child_joint[int(j.child_body().index())] = j
    if plant.num_positions() != plant.num_velocities():
        raise ValueError("the dynamics core needs nq == nv")
    world_index = int(plant.world_body().index())

    # For every body: its mobilized ancestor through welds (node joint or None =
    # world) and the pose of the body in that ancestor's Drake body frame.
    anc_cache = {}

    def resolve(body):
        bi = int(body.index())
        if bi in anc_cache:
            return anc_cache[bi]
        if bi == world_index:
            res = (None, np.eye(3), np.zeros(3))
        else:
            j = child_joint.get(bi)
            if j is None:
                raise ValueError(f"body {body.name()!r} has no inboard joint")
            if j.type_name() == "weld":
                anc, R_AP, p_AP = resolve(j.parent_body())
                R_PF, p_PF = _pose(j.frame_on_parent().GetFixedPoseInBodyFrame())
                R_FM, p_FM = _pose(j.X_FM())
                R_BM, p_BM = _pose(j.frame_on_child().GetFixedPoseInBodyFrame())
                R_MB = R_BM.T
                p_MB = -R_MB @ p_BM
                R_AF = R_AP @ R_PF
                p_AF = p_AP + R_AP @ p_PF
                R_AM = R_AF @ R_FM
                p_AM = p_AF + R_AF @ p_FM
                res = (anc, R_AM @ R_MB, p_AM + R_AM @ p_MB)
            else:
                res = (j, np.eye(3), np.zeros(3))
        anc_cache[bi] = res
        return res

    dof_joints = sorted(
        (j for j in joints if j.type_name() != "weld"), key=lambda j: j.velocity_start()
    )
    n = len(dof_joints)
    if n != plant.num_velocities() or any(
        j.velocity_start() != k for k, j in enumerate(dof_joints)
    ):
        raise ValueError("joint velocity indices are not 0..n-1 one per joint")
    node_of = {int(j.index()): k for k, j in enumerate(dof_joints)}

    parent = np.full(n, -1, dtype=np.int64)
    jtype = np.zeros(n, dtype=np.int64)
    E = np.zeros((n, 3, 3))
    r = np.zeros((n, 3))
    mass = np.zeros(n)
    h = np.zeros((n, 3))
    Io = np.zeros((n, 3, 3))
    damping = np.zeros(n)
    Ir = np.zeros(n)
    # pose of node frame B'_i in Drake body frame of child body: R_CB', p_CB'
    node_in_body = []
    for k, j in enumerate(dof_joints):
        axis = np.array(
            j.revolute_axis() if j.type_name() == "revolute" else j.translation_axis(), dtype=float
        )
        R0 = _rotation_z_to(axis)
        R_CM, p_CM = _pose(j.frame_on_child().GetFixedPoseInBodyFrame())
        node_in_body.append((R_CM @ R0, p_CM))
        jtype[k] = REVOLUTE if j.type_name() == "revolute" else PRISMATIC
        damping[k] = float(np.sum(j.default_damping_vector()))

    for k, j in enumerate(dof_joints):
        anc, R_AP, p_AP = resolve(j.parent_body())
        R_PF, p_PF = _pose(j.frame_on_parent().GetFixedPoseInBodyFrame())
        R0 = _rotation_z_to(
            np.array(j.revolute_axis() if jtype[k] == REVOLUTE else j.translation_axis())
        )
        R_AF = R_AP @ R_PF @ R0
        p_AF = p_AP + R_AP @ p_PF
        if anc is None:
            R_XF, p_XF = R_AF, p_AF  # parent is the world frame
        else:
            pk = node_of[int(anc.index())]
            parent[k] = pk
            R_CB, p_CB = node_in_body[pk]  # node frame of parent in its body
            R_XF = R_CB.T @ R_AF
            p_XF = R_CB.T @ (p_AF - p_CB)
        E[k] = R_XF.T
        r[k] = p_XF

    # inertias: every body (not welded to world) adds to its mobilized ancestor
    gravity_on = set()
    for b in range(plant.num_bodies()):
        from pydrake.multibody.tree import BodyIndex

        body = plant.get_body(BodyIndex(b))
        if b == world_index:
            continue
        anc, R_AB, p_AB = resolve(body)
        if anc is None:
            continue
        k = node_of[int(anc.index())]
        gravity_on.add(bool(plant.gravity_field().is_enabled(body.model_instance())))
        M = (
            body.CalcSpatialInertiaInBodyFrame(context)
            if context is not None
            else body.default_spatial_inertia()
        )
        R_CB, p_CB = node_in_body[k]
        # pose of body in node frame
        R_NB = R_CB.T @ R_AB
        p_NB = R_CB.T @ (p_AB - p_CB)
        mk, hk, Ik = _inertia_in(M, R_NB, p_NB)
        mass[k] += mk
        h[k] += hk
        Io[k] += Ik

    if len(gravity_on) > 1:
        raise ValueError(
            "gravity is disabled for some model instances only; the dynamics "
            "core supports one gravity field for the whole tree"
        )
    g_W = np.array(plant.gravity_field().gravity_vector(), dtype=float)
    if gravity_on == {False}:
        g_W = np.zeros(3)

    from pydrake.multibody.tree import JointActuatorIndex

    for a in range(plant.num_actuators()):
        act = plant.get_joint_actuator(JointActuatorIndex(a))
        jt = act.joint()
        if int(jt.index()) in node_of:
            Ir[node_of[int(jt.index())]] += float(act.default_reflected_inertia())

    return KinematicTree(
        n=n,
        joint_names=[j.name() for j in dof_joints],
        joint_types=[j.type_name() for j in dof_joints],
        parent=parent,
        jtype=jtype,
        E=E,
        r=r,
        mass=mass,
        h=h,
        Io=Io,
        damping=damping,
        reflected_inertia=Ir,
        gravity_vector=g_W,
    )


@njit(cache=True)
def tree_views(fbuf, flayout):
    """(fdata, gravity_vector, work, sw, xm, ic, mm, lm, tauc) of a KinematicTree as
    views of its ``fbuf`` (the layout ``flayout``), for fused compiled kernels."""
    n, p, m = flayout[0], flayout[1], flayout[2]
    o = flayout[3:]
    fd = fbuf[o[0] : o[1]].reshape(n, NF)
    g = fbuf[o[1] : o[2]]
    work = fbuf[o[2] : o[3]].reshape(_NSLOT, p, m, 6)
    sw = fbuf[o[3] : o[4]].reshape(_NSW, p, m)
    xm = fbuf[o[4] : o[5]].reshape(n, 6, 6)
    ic = fbuf[o[5] : o[6]].reshape(n, 6, 6)
    mm = fbuf[o[6] : o[7]].reshape(n, n)
    lm = fbuf[o[7] : o[8]].reshape(n, n)
    tauc = fbuf[o[8] : o[9]].reshape(p, m)
    return fd, g, work, sw, xm, ic, mm, lm, tauc
