"""The bad-input catalogue (issue 15): every kind of bad input a user can give, run
through the installed ``ej-drake`` command's entry point in a process of its own.

Each case asserts the exit code (2: bad input or a diverged run), exactly one line on
stderr of the form ``ej-drake: error: FILE: KEY: ...`` naming the file and the key, no
"Traceback" anywhere on the terminal, and no output file left that looks valid
(metrics.json, run.npz, claims.json, report.md, check.json, ...): at most a FAILED
marker. Each case's command runs in a process of its own, forked from one that has
imported the package (module fixture; tests/cli_fork_server.py) to keep the suite
short.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Callable, Dict, List, Optional

import pytest

from ej_drake.robot import models_dir

SINGLE_URDF = models_dir() / "single_joint" / "single_joint.urdf"
CLI = Path(sys.executable).parent / "ej-drake"
#: Files a successful run writes; none may be left by a failed one.
VALID_LOOKING = {
    "metrics.json",
    "run.npz",
    "tracking.png",
    "torques.png",
    "replay.html",
    "claims.json",
    "report.md",
    "check.json",
    "check.md",
    "table.parquet",
}


def scenario(
    extra: str = "",
    robot: str = "single_joint",
    trajectory: str = "!Hold {positions: [0.0]}",
    controller: str = "!MotorPd {kp: [20.0], kd: [1.0]}",
    duration: str = "0.05",
) -> str:
    body = (
        f"robot: {robot}\ntrajectory: {trajectory}\ncontroller: {controller}\n"
        f"duration: {duration}\n"
    )
    return body + textwrap.dedent(extra)


def urdf(
    joint_type: str = "revolute",
    mass: str = "1.0",
    inertia: str = 'ixx="0.001" iyy="0.001" izz="0.001"',
    limit: str = "",
    base_joint: str = "",
) -> str:
    return textwrap.dedent(f"""\
        <?xml version="1.0"?>
        <robot name="arm">
          <link name="base"><inertial><mass value="1.0"/>
            <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
          <link name="link">
            <inertial><origin xyz="0 0 -0.5"/><mass value="{mass}"/>
              <inertia {inertia} ixy="0" ixz="0" iyz="0"/></inertial>
          </link>
          {base_joint}
          <joint name="joint" type="{joint_type}">
            <parent link="base"/><child link="link"/><axis xyz="0 1 0"/>
            {limit}
          </joint>
        </robot>
        """)


def robot(base_body: str = "base", spring: str = "!Linear {stiffness: 100.0}") -> str:
    base = f"base_body: {base_body}\n" if base_body else ""
    return (
        f"model: arm.urdf\n{base}joints:\n"
        f"  joint: !Elastic {{spring: {spring}, motor_inertia: 0.05}}\n"
    )


def own_robot(extra: str = "", **kw) -> str:
    """A scenario on the robot of robot.yaml (next to it)."""
    return scenario(extra, robot="robot.yaml", **kw)


GIUSTI = "!IdPb {kcb1: [%s], kcb2: [3500.0], kcb3: [50.0], lam: [%s], derivatives: model}"


@dataclasses.dataclass
class Case:
    id: str
    kind: str  # the class of bad input
    files: Dict[str, object]  # name -> text or bytes (s.yaml is the scenario)
    args: List[str]  # after `ej-drake`; {dir} is the case's folder
    file: Optional[str]  # what the error line must name as the file
    key: Optional[str]  # ... and as the key
    setup: Optional[Callable[[Path], None]] = None
    exit: int = 2
    out: Optional[str] = "out"  # output folder that must hold nothing valid-looking


def _run_args(*extra):
    return ["run", "{dir}/s.yaml", "--out", "{dir}/out", *extra]


def _make_file(name, text="keep me\n"):
    def setup(d: Path):
        (d / name).write_text(text)

    return setup


def _nested(depth: int) -> str:
    return "robot: single_joint\nduration: " + "[" * depth + "1" + "]" * depth + "\n"


def _alias_bomb() -> str:
    lines = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for k in range(1, 9):
        refs = ", ".join([f"*a{k - 1}"] * 10)
        lines.append(f"a{k}: &a{k} [{refs}]")
    return "\n".join(lines) + "\nrobot: single_joint\n"


def _good_run_first(d: Path):
    """An earlier good run into d/out (then the case's failing run into the same out)."""
    (d / "good.yaml").write_text(scenario())
    proc = subprocess.run(
        [str(CLI), "run", str(d / "good.yaml"), "--out", str(d / "out")],
        capture_output=True,
        text=True,
        cwd=d,
    )
    assert proc.returncode == 0, proc.stderr
    assert (d / "out" / "metrics.json").is_file()
    (d / "out" / "notes.txt").write_text("the user's own file\n")


def _unwritable(d: Path):
    target = d / "locked"
    target.mkdir()
    target.chmod(0o500)


# An unwritable folder: root writes anywhere, so use /sys (read-only for root too).
UNWRITABLE = "/sys/ej_drake_out" if os.geteuid() == 0 else "{dir}/locked/out"

CASES = [
    # --- tracebacks: Drake or the OS raised instead of our checks ---
    Case(
        "urdf_unknown_joint_type",
        "traceback",
        {"s.yaml": own_robot(), "robot.yaml": robot(), "arm.urdf": urdf(joint_type="bogus")},
        _run_args(),
        "arm.urdf",
        "joint",
    ),
    Case(
        "urdf_cut_off",
        "traceback",
        {"s.yaml": own_robot(), "robot.yaml": robot(), "arm.urdf": urdf()[:300]},
        _run_args(),
        "arm.urdf",
        "line",
    ),
    Case(
        "zero_mass_link",
        "traceback",
        {
            "s.yaml": own_robot(),
            "robot.yaml": robot(),
            "arm.urdf": urdf(mass="0.0", inertia='ixx="0" iyy="0" izz="0"'),
        },
        _run_args(),
        "arm.urdf",
        "links.link.mass",
    ),
    Case(
        "unknown_integration_scheme",
        "traceback",
        {"s.yaml": scenario("simulator: {integration_scheme: euler2}\n")},
        _run_args(),
        "s.yaml",
        "simulator.integration_scheme",
    ),
    Case(
        "negative_max_step_size",
        "traceback",
        {"s.yaml": scenario("simulator: {max_step_size: -1}\n")},
        _run_args(),
        "s.yaml",
        "simulator.max_step_size",
    ),
    Case(
        "nan_sensor_noise_std",
        "traceback",
        {"s.yaml": scenario("sensor_noise: {position_std: .nan}\n")},
        _run_args(),
        "s.yaml",
        "sensor_noise.position_std",
    ),
    Case(
        "run_out_is_a_file",
        "traceback",
        {"s.yaml": scenario()},
        ["run", "{dir}/s.yaml", "--out", "{dir}/taken"],
        "taken",
        "--out",
        setup=_make_file("taken"),
        out=None,
    ),
    Case(
        "reproduce_out_is_a_file",
        "traceback",
        {},
        ["reproduce", "--paper", "ott", "--out", "{dir}/taken"],
        "taken",
        "--out",
        setup=_make_file("taken"),
        out=None,
    ),
    Case(
        "run_out_through_a_file",
        "traceback",
        {"s.yaml": scenario()},
        ["run", "{dir}/s.yaml", "--out", "{dir}/taken/sub"],
        "taken",
        "--out",
        setup=_make_file("taken"),
        out=None,
    ),
    Case(
        "reproduce_out_through_a_file",
        "traceback",
        {},
        ["reproduce", "--paper", "keppler", "--out", "{dir}/taken/sub"],
        "taken",
        "--out",
        setup=_make_file("taken"),
        out=None,
    ),
    Case(
        "run_out_unwritable",
        "traceback",
        {"s.yaml": scenario()},
        ["run", "{dir}/s.yaml", "--out", UNWRITABLE],
        "ej_drake_out" if os.geteuid() == 0 else "locked",
        "--out",
        setup=_unwritable,
        out=None,
    ),
    Case(
        "reproduce_out_unwritable",
        "traceback",
        {},
        ["reproduce", "--paper", "giusti", "--out", UNWRITABLE],
        "ej_drake_out" if os.geteuid() == 0 else "locked",
        "--out",
        setup=_unwritable,
        out=None,
    ),
    Case(
        "nested_5000_deep",
        "traceback",
        {"s.yaml": _nested(5000)},
        _run_args(),
        "s.yaml",
        "duration",
    ),
    Case(
        "floating_base_without_base_body",
        "traceback",
        {"s.yaml": own_robot(), "robot.yaml": robot(base_body=""), "arm.urdf": urdf()},
        _run_args(),
        "robot.yaml",
        "base_body",
    ),
    Case(
        "check_on_floating_base",
        "traceback",
        {"s.yaml": own_robot(), "robot.yaml": robot(base_body=""), "arm.urdf": urdf()},
        ["check", "{dir}/s.yaml", "--out", "{dir}/out"],
        "robot.yaml",
        "base_body",
    ),
    # --- Drake aborts ---
    Case(
        "nan_duration",
        "abort",
        {"s.yaml": scenario(duration=".nan")},
        _run_args(),
        "s.yaml",
        "duration",
    ),
    Case(
        "nan_log_period",
        "abort",
        {"s.yaml": scenario("log_period: .nan\n")},
        _run_args(),
        "s.yaml",
        "log_period",
    ),
    Case(
        "cli_duration_nan",
        "abort",
        {"s.yaml": scenario()},
        _run_args("--duration", "nan"),
        "s.yaml",
        "--duration",
    ),
    Case(
        "cli_duration_negative",
        "abort",
        {"s.yaml": scenario()},
        _run_args("--duration", "-1"),
        "s.yaml",
        "--duration",
    ),
    Case(
        "inf_gain",
        "abort",
        {"s.yaml": scenario(controller="!MotorPd {kp: [.inf], kd: [1.0]}")},
        _run_args(),
        "s.yaml",
        "controller.kp",
    ),
    # --- accepted silently with valid-looking results ---
    Case(
        "nan_control_period",
        "silent",
        {"s.yaml": scenario("control_period: .nan\n")},
        _run_args(),
        "s.yaml",
        "control_period",
    ),
    Case(
        "nan_accuracy",
        "silent",
        {"s.yaml": scenario("simulator: {accuracy: .nan}\n")},
        _run_args(),
        "s.yaml",
        "simulator.accuracy",
    ),
    Case(
        "negative_payload",
        "silent",
        {"s.yaml": scenario("payload: {mass: -3.0, body: link}\n")},
        _run_args(),
        "s.yaml",
        "payload.mass",
    ),
    Case(
        "hold_outside_joint_limits",
        "silent",
        {
            "s.yaml": own_robot(trajectory="!Hold {positions: [1.5]}"),
            "robot.yaml": robot(),
            "arm.urdf": urdf(limit='<limit lower="-0.5" upper="0.5" effort="100" velocity="10"/>'),
        },
        _run_args(),
        "s.yaml",
        "trajectory",
    ),
    Case(
        "offset_outside_joint_limits",
        "silent",
        {
            "s.yaml": own_robot("initial_offset: [0.7]\n"),
            "robot.yaml": robot(),
            "arm.urdf": urdf(limit='<limit lower="-0.5" upper="0.5" effort="100" velocity="10"/>'),
        },
        _run_args(),
        "s.yaml",
        "initial_offset",
    ),
    Case(
        "urdf_negative_mass",
        "silent",
        {"s.yaml": own_robot(), "robot.yaml": robot(), "arm.urdf": urdf(mass="-1.0")},
        _run_args(),
        "arm.urdf",
        "links.link.mass",
    ),
    Case(
        "urdf_inertia_not_positive_definite",
        "silent",
        {
            "s.yaml": own_robot(),
            "robot.yaml": robot(),
            "arm.urdf": urdf(inertia='ixx="-0.001" iyy="0.001" izz="0.001"'),
        },
        _run_args(),
        "arm.urdf",
        "links.link.inertia",
    ),
    Case(
        "urdf_inertia_triangle_inequality",
        "silent",
        {
            "s.yaml": own_robot(),
            "robot.yaml": robot(),
            "arm.urdf": urdf(inertia='ixx="0.001" iyy="0.001" izz="0.01"'),
        },
        _run_args(),
        "arm.urdf",
        "links.link.inertia",
    ),
    Case(
        "duplicate_key",
        "silent",
        {"s.yaml": scenario("duration: 0.1\n")},
        _run_args(),
        "s.yaml",
        "duration",
    ),
    Case(
        "duplicate_key_in_robot",
        "silent",
        {"s.yaml": own_robot(), "arm.urdf": urdf(), "robot.yaml": robot() + "  joint: !Rigid {}\n"},
        _run_args(),
        "robot.yaml",
        "joint",
    ),
    # --- messages that named no file ---
    Case(
        "gain_wrong_length",
        "no file",
        {"s.yaml": scenario(controller="!MotorPd {kp: [20.0, 20.0], kd: [1.0]}")},
        _run_args(),
        "s.yaml",
        "controller.kp",
    ),
    Case(
        "negative_gain",
        "no file",
        {"s.yaml": scenario(controller="!MotorPd {kp: [-20.0], kd: [1.0]}")},
        _run_args(),
        "s.yaml",
        "controller.kp",
    ),
    Case(
        "nan_gain",
        "no file",
        {"s.yaml": scenario(controller="!MotorPd {kp: [20.0], kd: [.nan]}")},
        _run_args(),
        "s.yaml",
        "controller.kd",
    ),
    Case(
        "lambda_not_positive",
        "no file",
        {"s.yaml": scenario(controller=GIUSTI % ("120000.0", "0.0"))},
        _run_args(),
        "s.yaml",
        "controller.lam",
    ),
    Case(
        "k_cb_not_hurwitz",
        "no file",
        {"s.yaml": scenario(controller=GIUSTI % ("1.0e+7", "40.0"))},
        _run_args(),
        "s.yaml",
        "controller.kcb",
    ),
    Case(
        "negative_sensor_noise_std",
        "no file",
        {"s.yaml": scenario("sensor_noise: {velocity_std: -1.0e-3}\n")},
        _run_args(),
        "s.yaml",
        "sensor_noise.velocity_std",
    ),
    Case(
        "negative_kalman_std",
        "no file",
        {
            "s.yaml": scenario(
                "estimator: {position_std: -1.0e-4}\n",
                controller=GIUSTI.replace("model", "estimate") % ("120000.0", "40.0"),
            )
        },
        _run_args(),
        "s.yaml",
        "estimator.position_std",
    ),
    Case(
        "unknown_robot",
        "no file",
        {"s.yaml": scenario(robot="no_such_robot")},
        _run_args(),
        "s.yaml",
        "robot",
    ),
    Case(
        "unknown_payload_body",
        "no file",
        {"s.yaml": scenario("payload: {mass: 1.0, body: hand}\n")},
        _run_args(),
        "s.yaml",
        "payload.body",
    ),
    Case(
        "via_times_not_increasing",
        "no file",
        {
            "s.yaml": scenario(
                trajectory="!ViaPoints {times: [0.0, 0.5, 0.4], positions: [[0.0], [0.1], [0.2]]}"
            )
        },
        _run_args(),
        "s.yaml",
        "trajectory.times",
    ),
    Case(
        "natural_frequency_zero",
        "no file",
        {
            "s.yaml": scenario(
                trajectory="!FilteredStep {start: [0.0], goal: [0.2], natural_frequency: 0}"
            )
        },
        _run_args(),
        "s.yaml",
        "trajectory.natural_frequency",
    ),
    Case(
        "binary_scenario_file",
        "no file",
        {"s.yaml": bytes(range(256)) * 4},
        _run_args(),
        "s.yaml",
        None,
    ),
    Case(
        "empty_scenario_file",
        "no file",
        {"s.yaml": "# nothing here\n"},
        _run_args(),
        "s.yaml",
        None,
    ),
    Case(
        "observer_gain_zero",
        "no file",
        {"s.yaml": scenario("observer: {gain: [0.0]}\n")},
        _run_args(),
        "s.yaml",
        "observer.gain",
    ),
    Case(
        "initial_offset_wrong_length",
        "no file",
        {"s.yaml": scenario("initial_offset: [0.1, 0.1]\n")},
        _run_args(),
        "s.yaml",
        "initial_offset",
    ),
    Case(
        "negative_stiffness_in_robot",
        "no file",
        {
            "s.yaml": own_robot(),
            "arm.urdf": urdf(),
            "robot.yaml": robot(spring="!Linear {stiffness: -5.0}"),
        },
        _run_args(),
        "robot.yaml",
        "joints.joint.spring",
    ),
    Case(
        "giusti_estimate_without_estimator",
        "no file",
        {"s.yaml": scenario(controller=GIUSTI.replace("model", "estimate") % ("120000.0", "40.0"))},
        _run_args(),
        "s.yaml",
        "estimator",
    ),
    Case(
        "discrete_plant_step_too_long",
        "no file",
        {"s.yaml": scenario("plant: discrete\ncontrol_period: 0.2\n")},
        _run_args(),
        "s.yaml",
        "control_period",
    ),
    Case(
        "check_tolerance_zero",
        "no file",
        {"s.yaml": scenario()},
        ["check", "{dir}/s.yaml", "--out", "{dir}/out", "--tolerance", "0"],
        "s.yaml",
        "--tolerance",
    ),
    Case("missing_scenario_file", "no file", {}, _run_args(), "s.yaml", None),
    # --- no end ---
    Case(
        "inf_duration",
        "no end",
        {"s.yaml": scenario(duration=".inf")},
        _run_args(),
        "s.yaml",
        "duration",
    ),
    Case(
        "huge_duration",
        "no end",
        {"s.yaml": scenario(duration="1e9")},
        _run_args(),
        "s.yaml",
        "duration",
    ),
    Case(
        "diverging_loop",
        "no end",
        {
            "s.yaml": scenario(
                "control_period: 0.01\n",
                trajectory="!Hold {positions: [0.5]}",
                controller="!MotorPd {kp: [20.0], kd: [1.0e+4]}",
                duration="2.0",
            )
        },
        _run_args(),
        "s.yaml",
        "divergence",
    ),
    Case("yaml_alias_bomb", "no end", {"s.yaml": _alias_bomb()}, _run_args(), "s.yaml", None),
    # --- stale results ---
    Case(
        "failed_rerun_over_a_good_run",
        "stale",
        {"s.yaml": scenario(controller="!MotorPd {kp: [20.0], kd: [-1.0]}")},
        _run_args(),
        "s.yaml",
        "controller.kd",
        setup=_good_run_first,
    ),
    Case(
        "diverged_rerun_over_a_good_run",
        "stale",
        {
            "s.yaml": scenario(
                "control_period: 0.01\n",
                trajectory="!Hold {positions: [0.5]}",
                controller="!MotorPd {kp: [20.0], kd: [1.0e+4]}",
                duration="2.0",
            )
        },
        _run_args(),
        "s.yaml",
        "divergence",
        setup=_good_run_first,
    ),
]


#: Forks one process per command from one that has imported the package (see it).
SERVER = Path(__file__).parent / "cli_fork_server.py"


def _prepare(case: Case, root: Path):
    d = root / case.id
    d.mkdir()
    for name, content in case.files.items():
        path = d / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    if case.setup is not None:
        case.setup(d)
    args = [a.replace("{dir}", str(d)) for a in case.args]
    before = {p: p.read_bytes() for p in d.rglob("*") if p.is_file()}
    return d, args, before


def _run_case(case: Case, root: Path, server: subprocess.Popen) -> dict:
    d, args, before = _prepare(case, root)
    streams = {k: root / f"{case.id}.{k}" for k in ("stdout", "stderr")}
    request = {"argv": args, "cwd": str(d), "timeout": 240}
    request.update({k: str(p) for k, p in streams.items()})
    server.stdin.write(json.dumps(request) + "\n")
    server.stdin.flush()
    reply = server.stdout.readline()
    assert reply, f"the command server ended: {server.wait()}"
    reply = json.loads(reply)
    out = {k: p.read_text() for k, p in streams.items()}
    result = {"dir": d, "timeout": reply["timeout"], "before": before, **out}
    if not reply["timeout"]:
        result["code"] = reply["code"]
    return result


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Every case's command, one after the other, each in a process of its own forked
    from tests/cli_fork_server.py: the installed command's entry point run as its
    console script runs it (``sys.exit(main())`` at top level: exit code, stdout,
    stderr and any uncaught Traceback are the command's), without importing the
    package again for each of the ~60 commands (about 2 s each). The command's own
    file runs in test_yaml_1_2_float_is_accepted_by_the_command, _good_run_first and
    tests/test_cli.py."""
    assert CLI.is_file(), f"the installed command is missing: {CLI} (pip install -e .)"
    root = tmp_path_factory.mktemp("bad_input")
    server = subprocess.Popen(
        [sys.executable, str(SERVER), str(CLI)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "COLUMNS": "200"},
    )
    try:
        return {c.id: _run_case(c, root, server) for c in CASES}
    finally:
        server.stdin.close()
        server.wait(timeout=60)


def test_catalogue_covers_every_class():
    kinds = {c.kind for c in CASES}
    assert kinds == {"traceback", "abort", "silent", "no file", "no end", "stale"}, kinds
    assert len(CASES) >= 40 and len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case, results):
    r = results[case.id]
    assert not r["timeout"], f"no end within 240 s: {r['stderr']!r}"
    terminal = (r["stdout"] or "") + (r["stderr"] or "")
    assert "Traceback" not in terminal, terminal
    assert r["code"] == case.exit, (r["code"], terminal)
    lines = [ln for ln in r["stderr"].splitlines() if ln.strip()]
    # The progress bar writes to stderr too; the error is the last line, and the only
    # line that is not progress.
    errors = [ln for ln in lines if ln.startswith("ej-drake:")]
    others = [ln for ln in lines if not ln.startswith("ej-drake:") and "%" not in ln]
    assert len(errors) == 1 and not others, lines
    line = errors[0]
    assert line.startswith("ej-drake: error: "), line
    if case.file is not None:
        assert case.file in line, (case.file, line)
    if case.key is not None:
        rest = line.split(case.file, 1)[1] if case.file else line
        assert case.key in rest, (case.key, line)
    if case.out is not None:
        out = r["dir"] / case.out
        left = {p.name for p in out.rglob("*")} if out.exists() else set()
        assert not (left & VALID_LOOKING), f"valid-looking files left: {sorted(left)}"
        if out.exists() and left - {"notes.txt"}:
            assert (out / "FAILED").is_file(), sorted(left)
    # Nothing the user had was changed or removed (our own earlier outputs in out/,
    # listed in its manifest, may go).
    for path, data in r["before"].items():
        if path.parent.name == "out" and path.name != "notes.txt":
            continue
        assert path.is_file() and path.read_bytes() == data, f"{path} was changed"


def test_yaml_1_2_float_is_accepted_by_the_command(tmp_path):
    """The "wrong rejection" class: ``duration: 5e-2`` is a number (YAML 1.2, as in
    Drake's own loader), not a string; the run succeeds and writes its results."""
    (tmp_path / "s.yaml").write_text(scenario(duration="5e-2"))
    proc = subprocess.run(
        [str(CLI), "run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    import numpy as np

    t = np.load(tmp_path / "out" / "run.npz")["t"]
    assert abs(t[-1] - 0.05) < 1.5e-3, t[-1]
