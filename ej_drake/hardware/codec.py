"""Whole-message codecs of the contract's two messages of every control period.

The lcm-gen Python classes pack and unpack field by field (a ``struct`` call and a
list per array, then numpy arrays from the lists): some 30 us to decode a 7-DoF
status and 15 us to encode one, on each side of every period. Once the joint count is known the
messages have a fixed layout, so one precompiled ``struct.Struct`` in LCM's wire format
(big-endian, packed, the 8-byte type fingerprint first) reads or writes a whole
message in one call: half the time of lcm-gen's decoder and of the arrays built
from it. The bytes are lcm-gen's (tests/test_hardware_lcm.py checks both
directions). A message of any other length, fingerprint or count is left to the
lcm-gen decoder (:mod:`ej_drake.hardware.contract`), so what is rejected, and
why, does not change.
"""

from __future__ import annotations

import functools
import struct

import numpy as np
from drake import lcmt_panda_status

from ej_drake.hardware.lcmtypes import ejt_command

#: lcmt_panda_status's arrays, in wire order (rows of the 8 x n block).
STATUS_ARRAYS = (
    "joint_position",
    "joint_position_desired",
    "joint_velocity",
    "joint_velocity_desired",
    "joint_acceleration_desired",
    "joint_torque",
    "joint_torque_desired",
    "joint_torque_external",
)
#: The types' fingerprints: the first 8 bytes of any encoded message.
STATUS_FINGERPRINT = struct.unpack(">Q", lcmt_panda_status().encode()[:8])[0]
COMMAND_FINGERPRINT = struct.unpack(">Q", ejt_command().encode()[:8])[0]


@functools.lru_cache(maxsize=None)
def status_struct(n: int) -> struct.Struct:
    """lcmt_panda_status with ``n`` entries, as it is on the wire."""
    return struct.Struct(f">Qqi{8 * n}ddbqb")


#: The fixed parts of a status around its 8 x n block (status_struct's format).
_STATUS_HEAD = struct.Struct(">Qqi")
_STATUS_TAIL = struct.Struct(">dbqb")


@functools.lru_cache(maxsize=None)
def command_struct(n_m: int, n_desired: int) -> struct.Struct:
    """ejt_command with ``n_m`` torques and ``n_desired`` desired values."""
    return struct.Struct(f">Qqqi{n_m}di{n_desired}db")


def encode_status(
    t_utime: int, x, tau, u_full, qd_full, mode: int, rate: float, wall: int, control_mode: int
) -> bytes:
    """The bytes lcm-gen writes for a status with n = len(tau) entries: positions
    and velocities from x = [position; velocity], torques tau, applied torques and
    desired positions (each n, zero-padded), the other arrays 0."""
    n = len(tau)
    a = np.zeros((8, n))
    a[0], a[1], a[2], a[5], a[6] = x[:n], qd_full, x[n:], tau, u_full
    return status_struct(n).pack(
        STATUS_FINGERPRINT, t_utime, n, *a.ravel().tolist(), rate, mode, wall, control_mode
    )


def decode_status(data: bytes, n: int):
    """(utime, x, tau, u (n entries), mode, rate, robot_utime) of a status with n
    entries in lcm-gen's layout, or None when ``data`` is not one (length,
    fingerprint, count): then lcm-gen's decoder has the last word."""
    s = status_struct(n)
    if len(data) != s.size:
        return None
    fingerprint, utime, count = _STATUS_HEAD.unpack_from(data, 0)
    if fingerprint != STATUS_FINGERPRINT or count != n:
        return None
    # the 8 x n block straight from the bytes (big-endian doubles, no tuple of floats)
    a = np.frombuffer(data, dtype=">f8", count=8 * n, offset=_STATUS_HEAD.size)
    a = a.astype(np.float64).reshape(8, n)
    rate, mode, wall = _STATUS_TAIL.unpack_from(data, _STATUS_HEAD.size + 64 * n)[:3]
    return utime, np.concatenate((a[0], a[2])), a[5], a[6], mode, rate, wall


def encode_command(wall: int, status_utime: int, u, desired, mode: int) -> bytes:
    """The bytes lcm-gen writes for an ejt_command."""
    u = np.asarray(u, float).ravel().tolist()
    d = np.asarray(desired, float).ravel().tolist()
    return command_struct(len(u), len(d)).pack(
        COMMAND_FINGERPRINT, wall, status_utime, len(u), *u, len(d), *d, mode
    )


def decode_command(data: bytes, n_m: int):
    """(status_utime, u, desired, mode, utime) of a command with n_m torques and
    5 n_m desired values, or None when ``data`` is not one (lcm-gen decides)."""
    s = command_struct(n_m, 5 * n_m)
    if len(data) != s.size:
        return None
    v = s.unpack(data)
    if v[0] != COMMAND_FINGERPRINT or v[3] != n_m or v[4 + n_m] != 5 * n_m:
        return None
    u = np.array(v[4 : 4 + n_m])
    desired = np.array(v[5 + n_m : 5 + 6 * n_m])
    return v[2], u, desired, v[-1], v[1]
