"""The driver contract over LCM (docs/hardware.md): channels, messages, units.

Channels (PREFIX is the driver's ``channel_prefix``, default ``EJ_``):

* PREFIX + STATUS, ``lcmt_panda_status``, robot -> controller, every control period;
* PREFIX + COMMAND, ``ejt_command``, controller -> robot, one per status received;
* PREFIX + JOINTS, ``lcmt_robot_state``, robot, every 100 periods (every 10 idle);
* PREFIX + RUN, ``lcmt_header``, the controller, once, into its log.

Status (Drake's ``lcmt_panda_status``, libfranka's RobotState) has
``num_joints = n_m + n_e`` entries: first the n_m measured joints (link side), then
the n_e elastic joints' motors. So ``[joint_position; joint_velocity]`` is the port
contract's ``measured_state = [q_m; theta; v_m; theta_dot]`` as it is. Torques (Nm):
``joint_torque`` the measured joint torque (the spring torque tau_e of an elastic
joint, on its link entry and its motor entry; the applied torque of a rigid joint),
``joint_torque_desired`` the motor torque applied over the period that ended at
``utime`` (a motor entry repeats its joint's). ``utime``: the robot time of the
sample (microseconds since the robot started), the clock a controller paces on;
``robot_utime``: the robot's wall clock when it published (microseconds since the
epoch). ``robot_mode``: ``kIdle`` (no command yet), ``kMove`` (commands applied),
``kReflex`` (the robot's safe law: its watchdog or a limit), ``kUserStopped``
(finished). ``control_command_success_rate``: the fraction of the last 100 periods
answered in time. The joints' names (``lcmt_robot_state.joint_name``): the n_m
measured joints' names, then ``motor:NAME`` per elastic joint.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from drake import lcmt_header, lcmt_panda_status, lcmt_robot_state

from ej_drake.hardware import codec
from ej_drake.hardware.lcmtypes import ejt_command

STATUS, COMMAND, JOINTS, RUN = "STATUS", "COMMAND", "JOINTS", "RUN"

#: Status ``robot_mode`` values (lcmt_panda_status's).
IDLE = lcmt_panda_status.kIdle
MOVE = lcmt_panda_status.kMove
REFLEX = lcmt_panda_status.kReflex
STOPPED = lcmt_panda_status.kUserStopped
#: The modes of normal operation, in which a controller keeps commanding; any other
#: (``kReflex``, ``kUserStopped``, ...) means the robot has left it (libfranka
#: raises a ControlException on a reflex).
NORMAL_MODES = (IDLE, MOVE)
#: The ``robot_mode`` names (libfranka's RobotMode).
ROBOT_MODE_NAMES = {
    lcmt_panda_status.kOther: "kOther",
    IDLE: "kIdle",
    MOVE: "kMove",
    lcmt_panda_status.kGuiding: "kGuiding",
    REFLEX: "kReflex",
    STOPPED: "kUserStopped",
    lcmt_panda_status.kAutomaticErrorRecovery: "kAutomaticErrorRecovery",
}

#: Command ``mode`` values.
MODE_CONTROL = ejt_command.MODE_CONTROL
MODE_SAFE = ejt_command.MODE_SAFE
MODE_FINISHED = ejt_command.MODE_FINISHED

#: Periods of the command success rate window (libfranka: 100 at 1 kHz).
SUCCESS_WINDOW = 100


class Rejected(ValueError):
    """A message that does not decode or does not fit the robot (counted, never fatal)."""


class WrongSize(Rejected):
    """A message of the contract's type with another robot's joint count."""


def robot_mode_name(mode: int) -> str:
    """``kReflex (4)``, or ``unknown (N)`` for a mode the contract does not name."""
    return f"{ROBOT_MODE_NAMES.get(int(mode), 'unknown')} ({int(mode)})"


def channels(prefix: str) -> dict:
    """{"STATUS": name, ...} of the contract's channels with ``prefix``."""
    return {k: prefix + k for k in (STATUS, COMMAND, JOINTS, RUN)}


def utime(t: float) -> int:
    """A time in s as integer microseconds (round to nearest)."""
    return int(round(t * 1e6))


def wall_utime() -> int:
    """The wall clock (CLOCK_REALTIME) in microseconds."""
    return time.time_ns() // 1000


@dataclasses.dataclass
class Status:
    """A decoded status: robot time t (s), measured_state x (2 (n_m + n_e)), measured
    torque tau (n_m + n_e), applied torque u (n_m), the robot's mode, its success rate
    and its wall clock at publish (us)."""

    utime: int
    x: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    mode: int
    success_rate: float
    robot_utime: int

    @property
    def t(self) -> float:
        return self.utime * 1e-6


def encode_status(t_utime: int, x, tau, u, q_d, mode: int, success_rate: float, n_m: int) -> bytes:
    """Bytes of a status: measured_state x = [q_m; theta; v_m; theta_dot], measured
    torque tau (n_m + n_e entries), applied torque u (n_m), echoed desired q_d (n_m)."""
    x = np.asarray(x, float)
    n = x.size // 2
    u_full, qd = np.zeros(n), np.zeros(n)
    u_full[:n_m] = u
    qd[:n_m] = q_d
    return codec.encode_status(
        int(t_utime),
        x,
        np.asarray(tau, float),
        u_full,
        qd,
        int(mode),
        float(success_rate),
        wall_utime(),
        lcmt_panda_status.CONTROL_MODE_TORQUE,
    )


def fill_motor_entries(u, elastic_in_measured) -> np.ndarray:
    """(n_m + n_e,) of per-joint values u (n_m) with each motor entry its joint's."""
    u = np.asarray(u, float)
    return np.concatenate([u, u[np.asarray(elastic_in_measured, int)]])


def decode_status(data: bytes, n_m: int, n_e: int) -> Status:
    """A Status from bytes; :class:`Rejected` if it does not decode, has the wrong
    size, or holds a value that is not finite."""
    n = n_m + n_e
    fast = codec.decode_status(data, n)
    if fast is not None:
        t_us, x, tau, u_full, mode, rate, wall = fast
        if not (np.isfinite(x).all() and np.isfinite(tau).all()):  # (np.all costs 3 us)
            raise Rejected("status holds a value that is not finite")
        return Status(t_us, x, tau, u_full[:n_m], mode, rate, wall)
    try:
        msg = lcmt_panda_status.decode(data)
    except Exception as err:  # truncated, wrong type (fingerprint), garbage
        raise Rejected(f"status does not decode: {err}") from None
    if msg.num_joints != n:
        raise WrongSize(
            f"status has {msg.num_joints} entries, the scenario's robot {n} (n_m + n_e)"
        )
    x = np.concatenate([msg.joint_position, msg.joint_velocity])
    tau = np.asarray(msg.joint_torque, float)
    u = np.asarray(msg.joint_torque_desired[:n_m], float)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(tau))):
        raise Rejected("status holds a value that is not finite")
    return Status(
        msg.utime, x, tau, u, msg.robot_mode, msg.control_command_success_rate, msg.robot_utime
    )


@dataclasses.dataclass
class Command:
    """A decoded command: the status time it answers (us), torques u (n_m, Nm), the
    desired signal (5 n_m), mode, and the controller's wall clock at publish (us)."""

    status_utime: int
    u: np.ndarray
    desired: np.ndarray
    mode: int
    utime: int


def encode_command(status_utime: int, u, desired, mode: int = MODE_CONTROL) -> bytes:
    return codec.encode_command(wall_utime(), int(status_utime), u, desired, int(mode))


def decode_command(data: bytes, n_m: int) -> Command:
    """A Command from bytes; :class:`Rejected` if it does not decode, has the wrong
    size, an unknown mode or a torque that is not finite."""
    fast = codec.decode_command(data, n_m)
    if fast is not None:
        status_utime, u, desired, mode, wall = fast
        if not np.all(np.isfinite(u)):
            raise Rejected("command holds a torque that is not finite")
        if mode not in (MODE_CONTROL, MODE_SAFE, MODE_FINISHED):
            raise Rejected(f"command mode {mode} is unknown")
        return Command(status_utime, u, desired, mode, wall)
    try:
        msg = ejt_command.decode(data)
    except Exception as err:
        raise Rejected(f"command does not decode: {err}") from None
    if msg.num_joints != n_m:
        raise Rejected(f"command has {msg.num_joints} torques, the robot {n_m} joints")
    u = np.asarray(msg.joint_torque, float)
    if not np.all(np.isfinite(u)):
        raise Rejected("command holds a torque that is not finite")
    if msg.mode not in (MODE_CONTROL, MODE_SAFE, MODE_FINISHED):
        raise Rejected(f"command mode {msg.mode} is unknown")
    return Command(msg.status_utime, u, np.asarray(msg.desired, float), msg.mode, msg.utime)


def joint_names(layout) -> list:
    """The contract's entry names: the measured joints, then ``motor:NAME`` for each
    elastic joint."""
    return layout.measured_names() + [f"motor:{layout.names[i]}" for i in layout.elastic]


def encode_joints(t_utime: int, names, x) -> bytes:
    msg = lcmt_robot_state()
    msg.utime = int(t_utime)
    msg.num_joints = len(names)
    msg.joint_name = list(names)
    msg.joint_position = [float(v) for v in np.asarray(x, float)[: len(names)]]
    return msg.encode()


def decode_joints(data: bytes) -> list:
    try:
        return list(lcmt_robot_state.decode(data).joint_name)
    except Exception as err:
        raise Rejected(f"joints message does not decode: {err}") from None


def encode_run(scenario: str) -> bytes:
    """The run's header (first event of a control log): the scenario's path."""
    msg = lcmt_header()
    msg.utime = wall_utime()
    msg.frame_name = str(scenario)
    return msg.encode()


def decode_run(data: bytes) -> str:
    return lcmt_header.decode(data).frame_name


def default_url() -> str:
    """Drake's default LCM URL ($LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)."""
    from pydrake.lcm import DrakeLcm

    return DrakeLcm().get_lcm_url()
