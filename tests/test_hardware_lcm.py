"""ej-drake robot / control / replay over real LCM, in real processes
(docs/hardware.md).

Every test has its own LCM bus: udpm multicast on a port of its own with ttl=0
(the datagrams stay on this host; Linux loops multicast back through the default
route, or through `ip route add 224.0.0.0/4 dev lo` on a host without one; see
docs/hardware.md). Exactness is tested in lockstep; the real-time tests assert
counts and bounds only, never wall-clock times.
"""

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import lcm
import numpy as np
import pytest

from ej_drake.hardware import contract

REPO = Path(__file__).resolve().parents[1]
EJ = [sys.executable, "-m", "ej_drake.cli.main"]
#: The commands run outside the source checkout: ``python -m`` puts the working
#: folder first on sys.path, and a checkout's ej_drake/ lacks the shipped models of
#: an installed (non-editable) package.
OUTSIDE = tempfile.gettempdir()
#: Seconds a subprocess may take (a loaded 2-core machine).
LIMIT = 600


def bus_url(tag: int) -> str:
    port = 20000 + (os.getpid() * 37 + tag * 101) % 40000
    return f"udpm://239.255.76.67:{port}?ttl=0"


def start(args, log: Path):
    f = open(log, "w")
    return subprocess.Popen(EJ + args, stdout=f, stderr=subprocess.STDOUT, cwd=OUTSIDE)


def finish(proc, timeout=LIMIT) -> int:
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise


def pair(tmp, scenario, url, robot_args=(), control_args=(), duration=2.0):
    """Robot server and controller, lockstep; returns (robot rc, control rc, texts)."""
    robot = start(
        ["robot", str(scenario), "--lockstep", "--lcm", url, "--out", str(tmp / "robot")]
        + list(robot_args),
        tmp / "robot.txt",
    )
    try:
        ctl = subprocess.run(
            EJ
            + ["control", str(scenario), "--lockstep", "--lcm", url, "--out", str(tmp / "ctl")]
            + ["--duration", str(duration), "--no-replay"]
            + list(control_args),
            capture_output=True,
            text=True,
            timeout=LIMIT,
            cwd=OUTSIDE,
        )
        if ctl.returncode != 0:
            robot.kill()
        rc_robot = finish(robot)
    finally:
        if robot.poll() is None:
            robot.kill()
    return rc_robot, ctl, (tmp / "robot.txt").read_text()


def in_process(scenario, duration):
    from ej_drake.scenario import build_scenario, load_scenario, simulate

    loaded = load_scenario(scenario)
    return simulate(build_scenario(loaded, duration=duration), duration=duration)


def variant(tmp, name, extra: str) -> Path:
    """A copy of a shipped scenario with YAML lines appended (data paths absolute)."""
    text = (REPO / "diagrams" / f"{name}.yaml").read_text()
    text = text.replace("file: data/", f"file: {REPO / 'diagrams' / 'data'}/")
    path = tmp / f"{name}_variant.yaml"
    path.write_text(text + "\n" + extra + "\n")
    return path


def assert_equal_runs(tmp, ref, tol=1e-9, discrete=False):
    """The robot's true state equals the in-process run's at every control instant,
    and so does the torque the controller commanded. A RunLog row k of a control run
    holds the torque applied over [t_(k-1), t_k] (the status's); the in-process log
    of a continuous plant holds the same, a discrete plant's the torque of
    [t_k, t_(k+1)]; row 0 of a control run is the robot's idle torque."""
    n = len(ref.t)
    truth = np.load(tmp / "robot" / "run.npz")
    ctl = np.load(tmp / "ctl" / "run.npz")
    assert len(truth["t"]) >= n and len(ctl["t"]) == n
    assert np.max(np.abs(truth["t"][:n] - ref.t)) < 1e-12
    worst = {
        "robot q": np.max(np.abs(truth["q"][:n] - ref.q)),
        "robot theta": np.max(np.abs(truth["theta"][:n] - ref.theta)),
        "controller's torque": np.max(
            np.abs(
                ctl["motor_torque"][1:]
                - (ref.motor_torque[:-1] if discrete else ref.motor_torque[1:])
            )
        ),
    }
    print(worst)
    for what, err in worst.items():
        assert err <= tol, f"{what}: {err:.3g}"
    return worst


@pytest.fixture(scope="module")
def hand_arm(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hand_arm")
    rc_robot, ctl, text = pair(tmp, "hand_arm_move", bus_url(1))
    assert ctl.returncode == 0, ctl.stdout + ctl.stderr
    assert rc_robot == 0, text
    return tmp, ctl


@pytest.mark.timeout(1800)
def test_lockstep_hand_arm_move_equals_in_process(hand_arm):
    tmp, ctl = hand_arm
    ref = in_process("hand_arm_move", 2.0)
    worst = assert_equal_runs(tmp, ref)
    # The controller's log (the status it received) is the robot's state at the
    # control instants too.
    log = np.load(tmp / "ctl" / "run.npz")
    assert np.max(np.abs(log["q"] - ref.q)) <= 1e-9
    assert max(worst.values()) <= 1e-9


@pytest.mark.timeout(1800)
def test_timing_and_replay_from_the_log(hand_arm, tmp_path):
    tmp, ctl = hand_arm
    timing = json.loads((tmp / "ctl" / "timing.json").read_text())
    log = np.load(tmp / "ctl" / "run.npz")
    assert timing["periods"] == len(log["t"])  # every status answered once
    assert timing["watchdog_trips"] == 0 and timing["rejected_messages"] == 0
    assert (tmp / "ctl" / "latency.png").is_file() and (tmp / "ctl" / "run.lcmlog").is_file()
    out = tmp_path / "replayed"
    r = subprocess.run(
        EJ + ["replay", str(tmp / "ctl" / "run.lcmlog"), "--out", str(out), "--no-replay"],
        capture_output=True,
        text=True,
        timeout=LIMIT,
        cwd=OUTSIDE,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    a = json.loads((tmp / "ctl" / "metrics.json").read_text())
    b = json.loads((out / "metrics.json").read_text())
    assert a["max_error_norm"] == b["max_error_norm"] and a["final_error"] == b["final_error"]
    assert json.loads((out / "timing.json").read_text())["periods"] == timing["periods"]


@pytest.mark.timeout(1800)
@pytest.mark.parametrize(
    "plant,duration", [("discrete", 2.0), ("continuous", 0.3)], ids=["discrete", "continuous"]
)
def test_lockstep_giusti_fwd_idpb_with_kalman_equals_in_process(tmp_path, plant, duration):
    # libfranka's 1000 Nm/s torque-rate limit (the driver's default) binds 5 times in
    # these 2 s of the fast trajectory with noisy sensors: lifted here, since the
    # in-process run has no rate limit.
    scenario = variant(
        tmp_path,
        "giusti_fast_fwd_idpb",
        f"plant: {plant}\ndriver: {{torque_rate_limit: 1.0e+6}}",
    )
    rc_robot, ctl, text = pair(
        tmp_path, scenario, bus_url(2 if plant == "discrete" else 3), duration=duration
    )
    assert ctl.returncode == 0, ctl.stdout + ctl.stderr
    assert rc_robot == 0, text
    assert_equal_runs(tmp_path, in_process(scenario, duration), discrete=plant == "discrete")


@pytest.mark.timeout(1800)
def test_garbage_messages_are_rejected_and_counted(tmp_path):
    """Truncated, wrong-size and foreign messages on both channels: counted by both
    sides, never a crash, and the lockstep run is still exact."""
    url = bus_url(4)
    stop = threading.Event()
    good = contract.encode_status(0, np.zeros(4), np.zeros(2), np.zeros(1), [0.0], 1, 0.0, 1)

    def spam():
        bus = lcm.LCM(url)
        junk = [b"\x00\x01\x02", good[:-5], good, contract.encode_command(0, [1.0, 2.0], [])]
        while not stop.is_set():
            for data in junk:
                bus.publish("EJ_STATUS", data)
                bus.publish("EJ_COMMAND", data)
            time.sleep(0.01)

    thread = threading.Thread(target=spam, daemon=True)
    thread.start()
    try:
        rc_robot, ctl, text = pair(tmp_path, "single_joint_step", url, duration=1.0)
    finally:
        stop.set()
        thread.join()
    assert ctl.returncode == 0, ctl.stdout + ctl.stderr
    assert rc_robot == 0, text
    timing = json.loads((tmp_path / "ctl" / "timing.json").read_text())
    robot = json.loads((tmp_path / "robot" / "robot.json").read_text())
    assert timing["rejected_messages"] > 0 and robot["commands_rejected"] > 0
    assert_equal_runs(tmp_path, in_process("single_joint_step", 1.0))


def test_the_whole_message_codecs_write_and_read_lcm_gens_bytes():
    """ej_drake.hardware.codec packs a status and a command in one struct call: the
    bytes are lcm-gen's, and what lcm-gen writes reads back the same."""
    from drake import lcmt_panda_status

    from ej_drake.hardware.lcmtypes import ejt_command

    rng = np.random.default_rng(3)
    n_m, n_e = 7, 4
    n = n_m + n_e
    x, tau = rng.normal(size=2 * n), rng.normal(size=n)
    u, q_d, desired = rng.normal(size=n_m), rng.normal(size=n_m), rng.normal(size=5 * n_m)
    data = contract.encode_status(123456, x, tau, u, q_d, contract.MOVE, 0.97, n_m)
    msg = lcmt_panda_status.decode(data)
    assert msg.encode() == data
    assert list(msg.joint_position) == list(x[:n]) and list(msg.joint_velocity) == list(x[n:])
    assert (
        list(msg.joint_torque) == list(tau)
        and list(msg.joint_torque_desired) == list(u) + [0.0] * n_e
    )
    assert list(msg.joint_position_desired) == list(q_d) + [0.0] * n_e
    assert msg.robot_mode == contract.MOVE and msg.control_mode == msg.CONTROL_MODE_TORQUE
    st = contract.decode_status(msg.encode(), n_m, n_e)
    assert st.utime == 123456 and np.array_equal(st.x, x) and np.array_equal(st.tau, tau)
    assert np.array_equal(st.u, u) and st.mode == contract.MOVE and st.success_rate == 0.97
    assert st.robot_utime == msg.robot_utime
    data = contract.encode_command(99, u, desired, contract.MODE_SAFE)
    cmd = ejt_command.decode(data)
    assert cmd.encode() == data and cmd.status_utime == 99 and cmd.mode == contract.MODE_SAFE
    assert list(cmd.joint_torque) == list(u) and list(cmd.desired) == list(desired)
    back = contract.decode_command(cmd.encode(), n_m)
    assert back.status_utime == 99 and np.array_equal(back.u, u)
    assert np.array_equal(back.desired, desired) and back.utime == cmd.utime
    # What the one-call path does not take is lcm-gen's to reject, as before.
    with pytest.raises(contract.WrongSize):
        contract.decode_status(contract.encode_status(0, x[:4], tau[:2], u[:1], [0], 1, 0, 1), 7, 4)
    with pytest.raises(contract.Rejected):
        contract.decode_status(data, n_m, n_e)
    bad = np.array(u)
    bad[2] = np.nan
    with pytest.raises(contract.Rejected, match="not finite"):
        contract.decode_command(contract.encode_command(1, bad, desired), n_m)


def test_a_mismatched_robot_is_refused(tmp_path):
    url = bus_url(5)
    robot = start(["robot", "single_joint_step", "--lcm", url], tmp_path / "robot.txt")
    try:
        r = subprocess.run(
            EJ + ["control", "hand_arm_move", "--lcm", url, "--out", str(tmp_path / "c")],
            capture_output=True,
            text=True,
            timeout=LIMIT,
            cwd=OUTSIDE,
        )
    finally:
        robot.send_signal(signal.SIGINT)
        finish(robot)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "does not match" in lines[0] and "entries" in lines[0], r.stderr


def test_a_robot_far_from_the_start_is_refused(tmp_path):
    url = bus_url(6)
    moved = variant(tmp_path, "single_joint_step", "initial_offset: [0.3]")
    robot = start(["robot", str(moved), "--lcm", url], tmp_path / "robot.txt")
    try:
        r = subprocess.run(
            EJ + ["control", "single_joint_step", "--lcm", url, "--out", str(tmp_path / "c")],
            capture_output=True,
            text=True,
            timeout=LIMIT,
            cwd=OUTSIDE,
        )
    finally:
        robot.send_signal(signal.SIGINT)
        finish(robot)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "q_d(0)" in lines[0] and "joint 'joint'" in lines[0], r.stderr


def _wait_for(url, channel, procs=(), timeout=LIMIT):
    """The first message on ``channel`` (bytes), waiting up to ``timeout`` s; fails
    at once if one of ``procs`` (robot, controller) has exited meanwhile."""
    import select

    bus = lcm.LCM(url)
    got = []
    bus.subscribe(channel, lambda c, d: got.append(d))
    end = time.monotonic() + timeout
    while not got and time.monotonic() < end:
        if select.select([bus.fileno()], [], [], 0.5)[0]:
            bus.handle()
        dead = [p.args for p in procs if p.poll() is not None]
        assert got or not dead, f"exited before anything on {channel}: {dead}"
    assert got, f"nothing on {channel} within {timeout} s"
    return bus, got


def test_robot_killed_controller_enters_safe_law_and_exits_nonzero(tmp_path):
    url = bus_url(7)
    # The robot's watchdog at 2 s: a stall of the loaded machine must not trip it
    # before the kill (the full suite once saw kReflex at t = 0.057 s); the
    # controller's stays the shipped 20 periods, the one this test is about.
    scenario = variant(tmp_path, "single_joint_step", "driver: {watchdog_periods: 2000}")
    robot = start(["robot", str(scenario), "--lcm", url], tmp_path / "robot.txt")
    ctl = start(
        ["control", "single_joint_step", "--lcm", url, "--duration", "600", "--no-replay"]
        + ["--out", str(tmp_path / "c")],
        tmp_path / "ctl.txt",
    )
    try:
        _wait_for(url, "EJ_COMMAND", (robot, ctl))
        time.sleep(0.5)
        robot.kill()
        rc = finish(ctl)
    finally:
        for p in (robot, ctl):
            if p.poll() is None:
                p.kill()
    text = (tmp_path / "ctl.txt").read_text()
    errors = [line for line in text.splitlines() if line.startswith("ej-drake: error:")]
    assert rc == 1, text
    assert len(errors) == 1 and "watchdog" in errors[0] and "20 control periods" in errors[0]
    # Its last command is the safe law.
    log = lcm.EventLog(str(tmp_path / "c" / "run.lcmlog"), "r")
    last = [ev for ev in log if ev.channel == "EJ_COMMAND"][-1]
    assert contract.decode_command(last.data, 1).mode == contract.MODE_SAFE


def test_robot_leaves_normal_operation_controller_stops_and_exits_nonzero(tmp_path):
    """The robot's watchdog trips (every command lost after the first 300: a link
    broken one way) and its status reports kReflex: the controller stops commanding,
    names the mode in one line, writes its files and exits 1 (libfranka raises a
    ControlException on a reflex)."""
    url = bus_url(12)
    # Watchdogs of 2 s on both sides: only the cut trips the robot's, not the stalls
    # of a loaded machine.
    scenario = variant(tmp_path, "single_joint_step", "driver: {watchdog_periods: 2000}")
    robot = start(
        ["robot", str(scenario), "--lcm", url, "--cut-commands", "300"]
        + ["--out", str(tmp_path / "r")],
        tmp_path / "robot.txt",
    )
    try:
        r = subprocess.run(
            EJ
            + ["control", str(scenario), "--lcm", url, "--duration", "600", "--no-replay"]
            + ["--out", str(tmp_path / "c")],
            capture_output=True,
            text=True,
            timeout=LIMIT,
            cwd=OUTSIDE,
        )
    finally:
        robot.send_signal(signal.SIGINT)
        finish(robot)
    assert r.returncode == 1, r.stdout + r.stderr
    errors = [line for line in r.stdout.splitlines() if line.startswith("ej-drake: error:")]
    assert len(errors) == 1, r.stdout + r.stderr
    assert "left normal operation" in errors[0] and "robot_mode kReflex (4)" in errors[0]
    assert "stopped commanding" in errors[0], errors[0]
    timing = json.loads((tmp_path / "c" / "timing.json").read_text())
    assert timing["robot_stops"] == 1 and timing["watchdog_trips"] == 0, timing
    summary = json.loads((tmp_path / "r" / "robot.json").read_text())
    assert summary["watchdog_trips"] == 1 and summary["commands_applied"] == 300, summary
    # The log holds the reflex status, and no command answers a status in reflex.
    log = lcm.EventLog(str(tmp_path / "c" / "run.lcmlog"), "r")
    events = list(log)
    log.close()
    statuses = [contract.decode_status(ev.data, 1, 1) for ev in events if ev.channel == "EJ_STATUS"]
    reflex = {s.utime for s in statuses if s.mode == contract.REFLEX}
    answered = [contract.decode_command(ev.data, 1) for ev in events if ev.channel == "EJ_COMMAND"]
    assert reflex and not reflex & {c.status_utime for c in answered}
    assert answered[-1].mode == contract.MODE_CONTROL  # nothing sent after the reflex


def test_controller_killed_robot_holds_safe(tmp_path):
    url = bus_url(8)
    robot = start(
        ["robot", "hand_arm_hold", "--lcm", url, "--out", str(tmp_path / "r")],
        tmp_path / "robot.txt",
    )
    ctl = start(
        ["control", "hand_arm_hold", "--lcm", url, "--duration", "600", "--no-replay"]
        + ["--out", str(tmp_path / "c")],
        tmp_path / "ctl.txt",
    )
    try:
        bus, _ = _wait_for(url, "EJ_COMMAND", (robot, ctl))
        time.sleep(0.5)
        ctl.kill()
        finish(ctl)
        import select

        statuses = []
        bus.subscribe("EJ_STATUS", lambda c, d: statuses.append(d))
        t_end = None
        while t_end is None or (statuses and contract.decode_status(statuses[-1], 4, 4).t < t_end):
            if select.select([bus.fileno()], [], [], 1.0)[0]:
                bus.handle()
            if statuses and t_end is None:
                t_end = contract.decode_status(statuses[0], 4, 4).t + 2.5
    finally:
        robot.send_signal(signal.SIGINT)
        finish(robot)
    decoded = [contract.decode_status(d, 4, 4) for d in statuses]
    x = np.array([s.x for s in decoded])
    assert decoded[-1].mode == contract.REFLEX  # the robot's watchdog tripped: safe law
    assert np.all(np.abs(x[:, :8] - x[0, :8]) < 0.1)  # positions stay within 0.1 rad
    assert np.all(np.abs(x[:, 8:]) < 1.0)  # and velocities small
    summary = json.loads((tmp_path / "r" / "robot.json").read_text())
    assert summary["watchdog_trips"] == 1


def test_dropped_and_delayed_status_are_counted(tmp_path):
    url = bus_url(9)
    # A watchdog of 5 s: this test counts faults, a loaded machine must not stop it.
    scenario = variant(tmp_path, "single_joint_step", "driver: {watchdog_periods: 5000}")
    robot = start(
        ["robot", str(scenario), "--lcm", url, "--drop-status", "0.02"]
        + ["--delay-status", "0.02", "--delay-ms", "2"],
        tmp_path / "robot.txt",
    )
    try:
        r = subprocess.run(
            EJ
            + ["control", str(scenario), "--lcm", url, "--duration", "2", "--no-replay"]
            + ["--out", str(tmp_path / "c")],
            capture_output=True,
            text=True,
            timeout=LIMIT,
            cwd=OUTSIDE,
        )
    finally:
        robot.send_signal(signal.SIGINT)
        finish(robot)
    assert r.returncode == 0, r.stdout + r.stderr
    timing = json.loads((tmp_path / "c" / "timing.json").read_text())
    assert timing["dropped_status"] > 0 and timing["delayed_status"] > 0, timing
    assert timing["success_rate"]["min"] < 1.0


@pytest.mark.timeout(1800)
def test_lockstep_7dof_arm_1khz_equals_in_process(tmp_path):
    """The fast variant of the real-time test: the 7-DoF arm at 1 kHz, lockstep."""
    rc_robot, ctl, text = pair(tmp_path, "centauro_arm_fast_pd", bus_url(10), duration=1.0)
    assert ctl.returncode == 0, ctl.stdout + ctl.stderr
    assert rc_robot == 0, text
    assert_equal_runs(tmp_path, in_process("centauro_arm_fast_pd", 1.0))
    timing = json.loads((tmp_path / "ctl" / "timing.json").read_text())
    assert timing["periods"] == 1001 and timing["watchdog_trips"] == 0


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_real_time_7dof_arm_10s_tracks_like_in_process(tmp_path):
    """10 s at 1 kHz in real time, both loops under SCHED_FIFO where permitted
    (docs/hardware.md: Real time in Python); the robot's watchdog must not trip (the
    controller would then stop with exit 1)."""
    url = bus_url(11)
    robot = start(["robot", "centauro_arm_fast_pd", "--lcm", url], tmp_path / "robot.txt")
    try:
        r = subprocess.run(
            EJ
            + ["control", "centauro_arm_fast_pd", "--lcm", url, "--duration", "10"]
            + ["--no-replay", "--out", str(tmp_path / "c")],
            capture_output=True,
            text=True,
            timeout=LIMIT,
            cwd=OUTSIDE,
        )
    finally:
        robot.send_signal(signal.SIGINT)
        finish(robot)
    assert r.returncode == 0, r.stdout + r.stderr
    ref = in_process("centauro_arm_fast_pd", 10.0)
    got = json.loads((tmp_path / "c" / "metrics.json").read_text())
    ref_err = float(np.max(np.linalg.norm(ref.error, axis=1)))
    assert abs(got["max_error_norm"] - ref_err) <= 0.1 * ref_err, (got["max_error_norm"], ref_err)
    timing = json.loads((tmp_path / "c" / "timing.json").read_text())
    log = np.load(tmp_path / "c" / "run.npz")
    assert timing["periods"] == len(log["t"])
