"""Bad input gives a clear error that names the item (issue 2)."""

import subprocess
import sys
import textwrap

import pytest

from ej_drake.robot import load_robot, models_dir
from ej_drake.scenario import build_scenario, load_scenario
from ej_drake.typed_yaml import ConfigError

SINGLE = models_dir() / "single_joint" / "single_joint.urdf"


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def robot_yaml(tmp_path, joint_entry, joint="joint", model=SINGLE):
    return write(
        tmp_path,
        "robot.yaml",
        f"""
        description: test robot
        model: {model}
        base_body: base
        joints:
          {joint}: {joint_entry}
        """,
    )


def scenario_yaml(tmp_path, body):
    return write(tmp_path, "scenario.yaml", body)


def test_unknown_scenario_key_names_file_and_path(tmp_path):
    path = scenario_yaml(
        tmp_path,
        """
        description: x
        robot: single_joint
        controller: !MotorPd {kp: [100], kd: [10], kpp: [1]}
        """,
    )
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert "scenario.yaml" in msg and "controller.kpp" in msg and "unknown key" in msg, msg


def test_wrong_value_type_names_key(tmp_path):
    path = scenario_yaml(tmp_path, "robot: single_joint\nduration: soon\n")
    with pytest.raises(ConfigError, match=r"scenario.yaml: duration: expected a number"):
        load_scenario(path)


def test_unknown_controller_tag(tmp_path):
    path = scenario_yaml(tmp_path, "robot: single_joint\ncontroller: !Magic {}\n")
    with pytest.raises(ConfigError, match=r"controller: unknown type tag '!Magic'"):
        load_scenario(path)


def test_gain_vector_of_wrong_length(tmp_path):
    path = scenario_yaml(
        tmp_path,
        """
        description: x
        robot: hand_arm
        trajectory: !Hold {positions: [0, 0, 0, 0]}
        controller: !MotorPd {kp: [100, 100], kd: [10, 10, 10, 10]}
        """,
    )
    with pytest.raises(ValueError, match=r"gain 'kp' has 2 entries; robot 'hand_arm' needs 4"):
        build_scenario(load_scenario(path))


def test_spec_naming_a_missing_joint(tmp_path):
    path = write(
        tmp_path,
        "robot.yaml",
        f"""
        model: {SINGLE}
        base_body: base
        joints:
          joint: !Elastic {{spring: !Linear {{stiffness: 100}}, motor_inertia: 0.05}}
          elbow: !Rigid {{}}
        """,
    )
    from ej_drake.robot import make_multibody_plant

    with pytest.raises(ValueError, match=r"names joint\(s\) \['elbow'\] that the model"):
        make_multibody_plant(load_robot(path))


def test_non_convex_spring(tmp_path):
    path = robot_yaml(
        tmp_path,
        "!Elastic {spring: !Cubic {linear: 100, cubic: -2000, max_deflection: 0.3},"
        " motor_inertia: 0.05}",
    )
    with pytest.raises(ValueError) as err:
        load_robot(path)
    msg = str(err.value)
    assert "joints.joint.spring" in msg and "Assumption 1" in msg, msg


def test_negative_stiffness(tmp_path):
    path = robot_yaml(tmp_path, "!Elastic {spring: !Linear {stiffness: -5}, motor_inertia: 0.05}")
    with pytest.raises(
        ValueError,
        match=r"robot.yaml: joints.joint.spring: spring stiffness is "
        r"-5.0 \(finite and > 0\)",
    ):
        load_robot(path)


def test_negative_inertia(tmp_path):
    path = robot_yaml(tmp_path, "!Elastic {spring: !Linear {stiffness: 100}, motor_inertia: -0.05}")
    with pytest.raises(
        ValueError,
        match=r"robot.yaml: joints.joint.motor_inertia: got -0.05 "
        r"\(finite and >= 0\)",
    ):
        load_robot(path)


@pytest.mark.parametrize("value", ["-0.05", ".nan"])
def test_negative_or_nan_spring_damping(tmp_path, value):
    path = robot_yaml(
        tmp_path,
        f"!Elastic {{spring: !Linear {{stiffness: 100}}, motor_inertia: 0.05, "
        f"spring_damping: {value}}}",
    )
    with pytest.raises(
        ValueError,
        match=r"robot.yaml: joints.joint.spring_damping: got .* "
        r"\(finite and >= 0\)",
    ):
        load_robot(path)


def test_negative_spring_damping_scale(tmp_path):
    path = scenario_yaml(tmp_path, "robot: single_joint\nspring_damping_scale: -1.0\n")
    with pytest.raises(
        ValueError,
        match=r"scenario.yaml: spring_damping_scale: got -1.0 "
        r"\(finite and >= 0\)",
    ):
        load_scenario(path)


def test_missing_model_file(tmp_path):
    path = robot_yaml(
        tmp_path,
        "!Elastic {spring: !Linear {stiffness: 100}, motor_inertia: 0.05}",
        model="no_such_arm.urdf",
    )
    with pytest.raises(FileNotFoundError, match=r"model file 'no_such_arm.urdf' not found"):
        load_robot(path)


def test_sigma_out_of_range(tmp_path):
    path = robot_yaml(tmp_path, "!Elastic {spring: !Fsj {sigma: 1.0}, motor_inertia: 0.4}")
    with pytest.raises(ValueError, match=r"sigma"):
        load_robot(path)


def test_unknown_robot_lists_shipped_ones():
    with pytest.raises(
        FileNotFoundError, match=r"unknown robot 'r2d2' \(a robot YAML path, or shipped: .*hand_arm"
    ):
        load_robot("r2d2")


def test_cli_bad_input_exits_2_with_one_line(tmp_path):
    path = scenario_yaml(tmp_path, "robot: single_joint\nbogus: 1\n")
    proc = subprocess.run(
        [sys.executable, "-m", "ej_drake.cli.main", "run", str(path), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=tmp_path,  # the installed package, not the source tree in the cwd
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "bogus" in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    proc = subprocess.run(
        [sys.executable, "-m", "ej_drake.cli.main", "run", "nothing_here.yaml"],
        capture_output=True,
        text=True,
        cwd=tmp_path,  # the installed package, not the source tree in the cwd
    )
    assert proc.returncode == 2 and "nothing_here.yaml: no such scenario file" in proc.stderr, (
        proc.stderr
    )


@pytest.mark.parametrize(
    "key,value,allowed",
    [
        ("measurement", "sideways", "motor|link"),
        ("virtual_derivatives", "both", "block|model|estimate"),
    ],
)
def test_giusti_reading_keys_reject_unknown_values(tmp_path, key, value, allowed):
    """The Giusti keys that choose the signals: anything but the documented values
    exits 2 with one line naming the file, the key and the allowed values."""
    path = scenario_yaml(
        tmp_path,
        f"""
        description: x
        robot: centauro_arm
        trajectory: !Hold {{positions: [0, 0.3, 0, 1.2, 0, 0.5, 0]}}
        controller: !FwdIdPb {{derivatives: estimate, {key}: {value}}}
        estimator: {{period: 0.001}}
        """,
    )
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ej_drake.cli.main",
            "run",
            str(path),
            "--duration",
            "0.01",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "scenario.yaml" in lines[0] and key in lines[0] and allowed in lines[0], lines[0]
