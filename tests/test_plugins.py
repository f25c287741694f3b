"""A user's own controller in scenario YAML: ej_drake.register_controller and the
ej_drake.controllers entry-point group."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ej_drake
from ej_drake.scenario import build_scenario, load_scenario, simulate

# The user's code, as a module text (also installed as a plugin package below).
PLUGIN = '''
import dataclasses
from typing import List

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


@dataclasses.dataclass
class ConstantTorque:
    """Every motor gets torque (Nm) plus gain times its motor angle."""
    torque: List[float] = dataclasses.field(default_factory=lambda: [0.0])
    gain: float = 0.0


class ConstantTorqueController(LeafSystem):
    def __init__(self, model, torque, gain):
        super().__init__()
        n = model.n_measured
        self._u = np.broadcast_to(np.asarray(torque, float), (n,)).copy()
        self._gain, self._model = float(gain), model
        self.DeclareVectorInputPort("desired", 5 * n)
        self._x = self.DeclareVectorInputPort("measured_state", model.measured_state_size)
        self.DeclareVectorOutputPort("motor_torque", n, self._calc)

    def _calc(self, context, out):
        q, theta, qd, theta_dot = self._model.split_measured(self._x.Eval(context))
        out.SetFromVector(self._u + self._gain * np.asarray(theta))


def build(config, model):
    return ConstantTorqueController(model, config.torque, config.gain)


def register():
    import ej_drake
    ej_drake.register_controller(ConstantTorque, build)
'''

SCENARIO = """\
robot: single_joint
trajectory: !Hold {positions: [0.0]}
controller: !ConstantTorque {torque: [2.5]}
control_period: 0.0
duration: 0.2
"""


def _module(tmp_path):
    pkg = tmp_path / "site" / "ej_plugin_example"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(PLUGIN)
    return pkg.parent


def test_register_controller_makes_a_yaml_tag(tmp_path):
    sys.path.insert(0, str(_module(tmp_path)))
    try:
        import ej_plugin_example as plugin

        plugin.register()
        path = tmp_path / "s.yaml"
        path.write_text(SCENARIO)
        loaded = load_scenario(path)
        assert type(loaded.scenario.controller).__name__ == "ConstantTorque"
        log = simulate(build_scenario(loaded))
        np.testing.assert_allclose(log.motor_torque, 2.5, rtol=0, atol=0)
        # The controller really acts: the link moves away from the hold.
        assert np.abs(log.q[-1, 0]) > 1e-3, log.q[-1]
        # A second, different class with the same tag is refused.
        import dataclasses

        other = dataclasses.make_dataclass("ConstantTorque", [("torque", float, 0.0)])
        with pytest.raises(ValueError, match="tag !ConstantTorque is taken"):
            ej_drake.register_controller(other, plugin.build)
        with pytest.raises(TypeError, match="not a dataclass"):
            ej_drake.register_controller(int, plugin.build)
    finally:
        sys.path.remove(str(tmp_path / "site"))


def test_entry_point_registers_for_the_command_line(tmp_path):
    """An installed package's ej_drake.controllers entry point: `ej-drake run` reads
    the tag without any Python from the user."""
    site = _module(tmp_path)
    dist = site / "ej_plugin_example-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: ej-plugin-example\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[ej_drake.controllers]\nconstant = ej_plugin_example:register\n"
    )
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.replace("torque: [2.5]", "torque: [1.5], gain: 0.0"))
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]).rstrip(
            os.pathsep
        ),
    }
    cli = Path(sys.executable).parent / "ej-drake"
    proc = subprocess.run(
        [str(cli), "run", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["max_motor_torque"] == [1.5], metrics
    # Without the plugin on the path the tag is unknown (exit 2, one line).
    proc = subprocess.run(
        [str(cli), "run", str(path), "--out", str(tmp_path / "o2")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 2 and "unknown type tag '!ConstantTorque'" in proc.stderr, proc.stderr


def _package(root, name="my_arm"):
    """A ROS-style package folder holding the single-joint URDF and a mesh-free copy."""
    from ej_drake.robot import models_dir

    pkg = root / name
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "package.xml").write_text(
        f"<package format='2'><name>{name}</name><version>0.1.0</version></package>\n"
    )
    text = (models_dir() / "single_joint" / "single_joint.urdf").read_text()
    (pkg / "urdf" / "arm.urdf").write_text(text)
    return pkg


ROBOT = """\
model: package://my_arm/urdf/arm.urdf
base_body: base
{packages}joints:
  joint: !Elastic {{spring: !Linear {{stiffness: 100.0}}, motor_inertia: 0.05}}
"""


def test_package_urls_resolve_through_drakes_package_map(tmp_path, monkeypatch):
    from ej_drake.robot import load_robot, make_multibody_plant

    _package(tmp_path / "src")
    spec = tmp_path / "robots" / "robot.yaml"
    spec.parent.mkdir()
    # 1. A package named in the robot file (a folder relative to it).
    spec.write_text(ROBOT.format(packages="packages: {my_arm: ../src/my_arm}\n"))
    robot = load_robot(spec)
    assert robot.model_path == (tmp_path / "src" / "my_arm" / "urdf" / "arm.urdf").resolve()
    assert make_multibody_plant(robot).num_velocities() == 1
    # 2. The same package found on ROS_PACKAGE_PATH.
    spec.write_text(ROBOT.format(packages=""))
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "src"))
    assert load_robot(spec).model_path.is_file()
    # 3. Unknown: one located error.
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    with pytest.raises(FileNotFoundError, match=r"robot.yaml: model: package 'my_arm' of "):
        load_robot(spec)
