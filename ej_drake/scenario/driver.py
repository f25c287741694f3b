"""The scenario key ``driver``: how ``ej-drake control`` reaches the robot.

``driver: !Lcm {url: ..., watchdog_periods: 20}`` drives the scenario's controller
over LCM against the driver contract of docs/hardware.md (status in, motor torques
out) instead of a simulated plant. ``ej-drake run`` and every other command ignore
the key: a scenario validated in simulation drives the robot unchanged.
"""

import dataclasses
import math

from ej_drake.errors import ScenarioError


@dataclasses.dataclass
class Lcm:
    """The LCM driver of ``ej-drake control`` (docs/hardware.md)."""

    # LCM URL; "" = Drake's default bus (``DrakeLcm().get_lcm_url()``, i.e.
    # $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0). --lcm overrides it.
    url: str = ""
    # Prefix of the contract's channels: PREFIX + STATUS, COMMAND, JOINTS, RUN.
    channel_prefix: str = "EJ_"
    # Control periods without a status (controller) or a fresh command (robot) in a
    # row after which the safe law takes over (libfranka's rule: 20).
    watchdog_periods: int = 20
    # The first status is refused if a measured link position is farther than this
    # from q_d(0) (rad).
    start_tolerance: float = 0.05
    # Largest change of a commanded motor torque per second (Nm/s, per joint;
    # libfranka's kMaxTorqueRate); inf = none.
    torque_rate_limit: float = 1000.0
    # A command must leave this fraction of a control period after its status
    # arrived; a later one is a missed deadline (counted; the robot may drop it).
    deadline: float = 0.5
    # Seconds to wait for the robot's first status.
    start_timeout: float = 60.0


def check_driver(spec, where) -> None:
    """Value checks of a ``driver`` entry (ScenarioError naming driver.KEY)."""
    if spec is None:
        return

    def need(ok, key, value, allowed):
        if not ok:
            raise ScenarioError(f"got {value!r}", file=where, key=f"driver.{key}", allowed=allowed)

    need(
        isinstance(spec.watchdog_periods, int) and spec.watchdog_periods >= 1,
        "watchdog_periods",
        spec.watchdog_periods,
        "an integer >= 1",
    )
    need(
        math.isfinite(spec.start_tolerance) and spec.start_tolerance > 0,
        "start_tolerance",
        spec.start_tolerance,
        "finite and > 0, in rad",
    )
    need(spec.torque_rate_limit > 0, "torque_rate_limit", spec.torque_rate_limit, "> 0 (Nm/s)")
    need(0 < spec.deadline <= 1, "deadline", spec.deadline, "in (0, 1], a fraction of a period")
    need(
        math.isfinite(spec.start_timeout) and spec.start_timeout > 0,
        "start_timeout",
        spec.start_timeout,
        "finite and > 0, in s",
    )
    need(bool(spec.channel_prefix), "channel_prefix", spec.channel_prefix, "a non-empty prefix")
