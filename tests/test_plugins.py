"""A user's own controller in scenario YAML: ej_drake.register_controller and the
ej_drake.controllers entry-point group."""

import json
import os
import subprocess
import sys
import typing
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


# --- register_controller refuses what the scenario loader cannot read (issue 27) ---


@pytest.fixture
def clean_registry():
    """Registrations of a test are undone after it (the registry and the scenario's
    controller field are process-wide)."""
    from ej_drake.controllers import registry
    from ej_drake.scenario.schema import Scenario

    entries = dict(registry._ENTRIES)
    annotation = Scenario.__annotations__["controller"]
    field_type = Scenario.__dataclass_fields__["controller"].type
    yield registry
    registry._ENTRIES.clear()
    registry._ENTRIES.update(entries)
    Scenario.__annotations__["controller"] = annotation
    Scenario.__dataclass_fields__["controller"].type = field_type


def _config(annotation, default, name="MyCfg", field="kp"):
    import dataclasses

    if callable(default) and not isinstance(default, type):
        spec = dataclasses.field(default_factory=default)
    else:
        spec = dataclasses.field(default=default)
    return dataclasses.make_dataclass(name, [(field, annotation, spec)])


def _build(config, model):  # never called: these configs are only loaded
    raise AssertionError("not built")


def _refused(config_type, builder=_build):
    from ej_drake.errors import PluginError

    with pytest.raises(PluginError) as info:
        ej_drake.register_controller(config_type, builder)
    text = str(info.value)
    assert "\n" not in text and text.startswith("register_controller: "), text
    return text


def _inner_factory():
    import dataclasses

    return dataclasses.make_dataclass("Inner", [("kp", list, dataclasses.field(default=None))])


REFUSED = [
    # (annotation, default, the line after "register_controller: ")
    (
        list,
        lambda: [80.0],
        "MyCfg.kp: type 'list' cannot be read from a scenario file (use List[float])",
    ),
    (
        list,
        lambda: [1, 2],
        "MyCfg.kp: type 'list' cannot be read from a scenario file (use List[int])",
    ),
    (
        typing.List,
        lambda: [1.0],
        "MyCfg.kp: type 'List' cannot be read from a scenario file (use List[float])",
    ),
    (
        tuple,
        (1.0, 2.0),
        "MyCfg.kp: type 'tuple' cannot be read from a scenario file (use List[float])",
    ),
    (
        typing.Tuple[float, float],
        (1.0, 2.0),
        "type 'Tuple[float, float]' cannot be read from a scenario file (use List[float])",
    ),
    (
        dict,
        lambda: {"a": 1.0},
        "MyCfg.kp: type 'dict' cannot be read from a scenario file (use Dict[str, float])",
    ),
    (typing.Dict[int, float], lambda: {}, "(use Dict[str, float])"),
    (
        typing.Mapping[str, float],
        lambda: {},
        "type 'Mapping[str, float]' cannot be read from a scenario file (use Dict[str, float])",
    ),
    (
        typing.List[typing.List[float]],
        lambda: [],
        "type 'List[List[float]]' cannot be read from a scenario file; Drake cannot "
        "create typing.List or typing.Dict there (use List[list[float]])",
    ),
    (typing.Dict[str, typing.List[float]], lambda: {}, "(use Dict[str, list[float]])"),
    (typing.Optional[typing.List[float]], None, "(use Optional[list[float]])"),
    (
        typing.Optional[list],
        None,
        "type 'Optional[list]' cannot be read from a scenario file (use Optional[list[float]])",
    ),
    (
        typing.Union[None, float],
        None,
        "type 'Union[None, float]' (None first) cannot be read from a scenario file "
        "(use Optional[float])",
    ),
    (
        typing.Union[float, str],
        1.0,
        "(use one type, Optional[T], or a Union of dataclasses picked by tag)",
    ),
    (
        typing.Any,
        1.0,
        "MyCfg.kp: type 'Any' cannot be read from a scenario file (use float, int, bool, "
        "str, List[...], Dict[str, ...], Optional[...], a dataclass)",
    ),
    (
        Path,
        Path("x"),
        "MyCfg.kp: type 'pathlib.Path' cannot be read from a scenario file (use str)",
    ),
    (bytes, b"", "(use str)"),
    (typing.Literal["a", "b"], "a", "(use str)"),
    (
        np.float64,
        1.0,
        "MyCfg.kp: type 'numpy.float64' cannot be read from a scenario file (use float)",
    ),
    (
        _inner_factory(),
        _inner_factory(),
        "MyCfg.kp.kp: type 'list' cannot be read from a scenario file (use List[float])",
    ),
]


@pytest.mark.parametrize(
    "annotation, default, line", REFUSED, ids=[f"{k}-{c[0]!r}"[:40] for k, c in enumerate(REFUSED)]
)
def test_register_controller_refuses_unreadable_field_types(
    clean_registry, annotation, default, line
):
    before = clean_registry.controller_types()
    text = _refused(_config(annotation, default))
    assert text.startswith("register_controller: MyCfg.kp") and text.endswith(line), text
    assert clean_registry.controller_types() == before  # nothing registered


def test_register_controller_refuses_missing_defaults_and_bad_builders(clean_registry):
    import dataclasses

    from ej_drake.errors import EjDrakeError, PluginError, ScenarioError, TagTakenError

    no_default = dataclasses.make_dataclass("NoDefault", [("kp", typing.List[float])])
    assert _refused(no_default) == (
        "register_controller: NoDefault.kp: has no default (give every field of NoDefault "
        "a default: the scenario loader creates NoDefault() and sets the keys a file gives)"
    )
    inner = dataclasses.make_dataclass("Gains", [("kd", float)])
    outer = _config(inner, None, name="Outer", field="gains")
    assert _refused(outer).startswith("register_controller: Outer.gains.kd: has no default")

    # Not a dataclass type (a class, an instance): a TypeError, as before.
    text = _refused(int)
    assert "is not a dataclass type" in text
    with pytest.raises(TypeError, match="not a dataclass"):
        ej_drake.register_controller(_config(float, 1.0)(), _build)

    assert _refused(_config(float, 1.0, name="Cfg"), builder=42) == (
        "register_controller: Cfg: the builder 42 is not callable "
        "(use a function builder(config, model) -> System)"
    )

    def post_init(self):
        raise ValueError("kp must be positive")

    raises = dataclasses.make_dataclass(
        "Raises", [("kp", float, -1.0)], namespace={"__post_init__": post_init}
    )
    assert _refused(raises).startswith(
        "register_controller: Raises() raises ValueError: kp must be positive"
    )

    # A built-in tag: a TagTakenError, also a ValueError (as before).
    clash = _config(typing.List[float], lambda: [1.0], name="MotorPd")
    with pytest.raises(TagTakenError) as info:
        ej_drake.register_controller(clash, _build)
    assert isinstance(info.value, ValueError) and isinstance(info.value, PluginError)
    assert str(info.value) == (
        "register_controller: the tag !MotorPd is taken by "
        "ej_drake.controllers.baseline.law.MotorPd; name the class differently"
    )
    # A programming error: ej-drake's own (exit 2 in the CLI), a TypeError, and not
    # bad input of a scenario file.
    assert issubclass(PluginError, EjDrakeError) and issubclass(PluginError, TypeError)
    assert not issubclass(PluginError, ScenarioError)


ACCEPTED = [
    # (annotation, default, YAML value, loaded value)
    (float, 1.0, "2", 2.0),
    (int, 1, "3", 3),
    (bool, True, "false", False),
    (str, "a", "b", "b"),
    (typing.List[float], lambda: [1.0], "[80.0]", [80.0]),
    (list[int], lambda: [], "[1, 2]", [1, 2]),
    (typing.List[list[float]], lambda: [], "[[1.0], [2.0, 3.0]]", [[1.0], [2.0, 3.0]]),
    (typing.Dict[str, float], lambda: {}, "{a: 1.5}", {"a": 1.5}),
    (dict[str, list[float]], lambda: {}, "{a: [1.5]}", {"a": [1.5]}),
    (typing.Optional[float], None, "2.5", 2.5),
    (typing.Optional[float], 1.0, "null", None),
    (typing.Optional[list[float]], None, "[1.0]", [1.0]),
    (np.ndarray, lambda: np.zeros(2), "[1.0, 2.0]", [1.0, 2.0]),
    (typing.Optional[np.ndarray], None, "[[1.0, 2.0]]", [[1.0, 2.0]]),
]


@pytest.mark.parametrize(
    "annotation, default, text, value",
    ACCEPTED,
    ids=[f"{k}-{c[0]!r}"[:40] for k, c in enumerate(ACCEPTED)],
)
def test_register_controller_accepts_what_the_loader_reads(
    clean_registry, tmp_path, annotation, default, text, value
):
    """Each accepted type really loads from a scenario file, and a wrong value is
    the loader's located one-line error (exit 2), never an internal error."""
    from ej_drake.errors import ConfigError

    ej_drake.register_controller(_config(annotation, default), _build)
    path = tmp_path / "s.yaml"
    path.write_text(f"robot: single_joint\ncontroller: !MyCfg {{kp: {text}}}\n")
    loaded = load_scenario(path).scenario.controller
    got = loaded.kp.tolist() if isinstance(loaded.kp, np.ndarray) else loaded.kp
    assert got == value and type(got) is type(value), (got, value)
    if annotation not in (str, typing.Optional[float]):
        path.write_text("robot: single_joint\ncontroller: !MyCfg {kp: {x: [a]}}\n")
        with pytest.raises(ConfigError, match=r"s\.yaml: controller\.kp"):
            load_scenario(path)


def test_register_controller_accepts_nested_dataclasses_unions_and_string_annotations(
    clean_registry, tmp_path, monkeypatch
):
    """``from __future__ import annotations`` (string annotations, which Drake's
    loader does not resolve) works: register_controller resolves them."""
    import types

    module = types.ModuleType("ej_plugin_future")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    exec(
        "from __future__ import annotations\n"
        "import dataclasses\n"
        "from typing import List, Optional, Union\n"
        "from pydrake.systems.analysis import SimulatorConfig\n"
        "@dataclasses.dataclass\n"
        "class Low:\n"
        "    kp: List[float] = dataclasses.field(default_factory=lambda: [1.0])\n"
        "@dataclasses.dataclass\n"
        "class High:\n"
        "    kd: float = 2.0\n"
        "@dataclasses.dataclass\n"
        "class Staged:\n"
        "    stages: List[Low] = dataclasses.field(default_factory=list)\n"
        "    mode: Union[Low, High] = dataclasses.field(default_factory=Low)\n"
        "    extra: Optional[High] = None\n"
        "    inner: SimulatorConfig = dataclasses.field(default_factory=SimulatorConfig)\n",
        module.__dict__,
    )
    ej_drake.register_controller(module.Staged, _build)
    path = tmp_path / "s.yaml"
    path.write_text(
        "robot: single_joint\ncontroller: !Staged\n  stages: [{kp: [3.0]}]\n"
        "  mode: !High {kd: 4.0}\n  extra: {kd: 5.0}\n  inner: {accuracy: 0.5}\n"
    )
    c = load_scenario(path).scenario.controller
    assert c.stages == [module.Low([3.0])] and c.mode == module.High(4.0)
    assert c.extra == module.High(5.0) and c.inner.accuracy == 0.5


def test_refused_entry_point_names_the_plugin(clean_registry, monkeypatch):
    """A plugin's refused registration, loaded through its entry point, is one
    PluginError line naming the entry point and the distribution (the CLI: exit 2)."""
    from ej_drake.errors import PluginError
    from ej_drake.scenario import plugins

    def register():
        ej_drake.register_controller(_config(list, lambda: [80.0], name="MyPd"), _build)

    class EntryPoint:
        name, value = "my_pd", "my_package.controllers:register"
        dist = type("Dist", (), {"name": "my-package"})()

        def load(self):
            return register

    import importlib.metadata

    from ej_drake.scenario import entry_points

    monkeypatch.setattr(entry_points, "_entry_points_loaded", False)
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda group: [EntryPoint()])
    with pytest.raises(PluginError) as info:
        plugins.load_entry_points()
    assert str(info.value) == (
        "ej_drake.controllers entry point 'my_pd = my_package.controllers:register' of "
        "my-package: register_controller: MyPd.kp: type 'list' cannot be read from a "
        "scenario file (use List[float])"
    )


# --- the module docstring's example, installed as a package and run as written ---


def _literal_blocks(doc: str) -> list:
    """The reST literal blocks (after a line ending in ``::``) of a docstring."""
    import textwrap

    lines, blocks, i = doc.splitlines(), [], 0
    while i < len(lines):
        if lines[i].rstrip().endswith("::"):
            j, body = i + 1, []
            while j < len(lines) and (not lines[j].strip() or lines[j].startswith("    ")):
                body.append(lines[j])
                j += 1
            blocks.append(textwrap.dedent("\n".join(body)).strip("\n") + "\n")
            i = j
        else:
            i += 1
    return blocks


def _fresh_env(root: Path, module_text: str, entry_points_text: str) -> Path:
    """A new virtual environment at ``root/venv`` that sees this interpreter's
    packages (ej_drake, drake, setuptools) through a .pth file, with the package
    ``my_package`` (``my_package/controllers.py`` = module_text, entry points as in
    entry_points_text) pip-installed into it: its python."""
    import site
    import sysconfig

    src = root / "src"
    (src / "my_package").mkdir(parents=True)
    (src / "my_package" / "__init__.py").write_text("")
    (src / "my_package" / "controllers.py").write_text(module_text)
    (src / "pyproject.toml").write_text(
        '[build-system]\nrequires = ["setuptools>=68"]\nbuild-backend = "setuptools.build_meta"\n\n'
        '[project]\nname = "my-package"\nversion = "0.1"\n\n'
        '[tool.setuptools]\npackages = ["my_package"]\n\n' + entry_points_text
    )
    venv = root / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=300
    )
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    ).stdout.strip()
    # addsitedir (not a plain path line) also runs the .pth files there: the
    # editable install of ej_drake is one.
    ours = [sysconfig.get_paths()["purelib"], *site.getsitepackages()]
    (Path(purelib) / "ej_drake_test_parent.pth").write_text(
        "".join(f"import site; site.addsitedir({p!r})\n" for p in dict.fromkeys(ours))
    )
    proc = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation"]
        + ["--no-index", str(src)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # The plugin's entry point is found in the new environment, from its own
    # site-packages (pip wrote the metadata there), and not in this one.
    proc = subprocess.run(
        [
            str(python),
            "-c",
            "from importlib.metadata import entry_points\n"
            "for ep in entry_points(group='ej_drake.controllers'):\n"
            "    print(ep.name, ep.value, ep.dist.name, ep.dist._path)\n",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    found = [line.split() for line in proc.stdout.splitlines()]
    assert [f[:3] for f in found] == [["my_pd", "my_package.controllers:register", "my-package"]]
    assert found[0][3].startswith(purelib), found
    from importlib.metadata import entry_points

    assert not [ep for ep in entry_points(group="ej_drake.controllers") if ep.name == "my_pd"]
    return python


EXAMPLE_SCENARIO = """\
robot: single_joint
trajectory: !Hold {positions: [0.1]}
controller: !MyPd {kp: [80.0], kd: [8.0]}
control_period: 0.0
duration: 0.2
"""


@pytest.mark.timeout(3000)
def test_docstring_example_installed_as_a_package_runs_from_the_command_line(tmp_path):
    """The example of ej_drake/scenario/plugins.py as written: its module and its
    entry-point table in a package, pip-installed into a fresh environment;
    ``ej-drake run`` on a scenario with ``!MyPd`` writes metrics.json (exit 0). The
    same package with ``kp: list`` is refused: exit 2 and one line naming MyPd.kp."""
    from ej_drake.scenario import plugins

    blocks = _literal_blocks(plugins.__doc__)
    module = next(b for b in blocks if "def register():" in b)
    table = next(b for b in blocks if 'entry-points."ej_drake.controllers"' in b)
    assert "kp: List[float] = " in module and 'my_pd = "my_package.controllers:register"' in table
    scenario = tmp_path / "my_pd.yaml"
    scenario.write_text(EXAMPLE_SCENARIO)

    def run(python, out):
        return subprocess.run(
            [str(python), "-m", "ej_drake.cli.main", "run", str(scenario), "--out", str(out)],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=900,
        )

    python = _fresh_env(tmp_path / "good", module, table)
    proc = run(python, tmp_path / "out")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert np.isfinite(metrics["max_motor_torque"][0]) and metrics["max_motor_torque"][0] > 0

    bad = module.replace("kp: List[float] = ", "kp: list = ")
    python = _fresh_env(tmp_path / "bad", bad, table)
    proc = run(python, tmp_path / "out_bad")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith("ej-drake: error: "), proc.stderr
    assert proc.stderr.rstrip().endswith(
        "register_controller: MyPd.kp: type 'list' cannot be read from a scenario file "
        "(use List[float])"
    ), proc.stderr
    assert "'my_pd = my_package.controllers:register' of my-package" in proc.stderr
    assert not (tmp_path / "out_bad").exists()


def test_register_controller_declares_its_storage_function(clean_registry, tmp_path):
    """A user controller registered with ``storage=`` is audited with it: the
    registry entry holds it, ``storage_for`` finds it for a built scenario, and
    anything but a StorageFunction is refused with one line."""
    import dataclasses as dc
    from typing import List

    from ej_drake.analysis.storage import STORAGE_FUNCTIONS, storage_for
    from ej_drake.controllers.baseline import MotorPd, build_motor_pd
    from ej_drake.controllers.storage import StorageFunction
    from ej_drake.errors import PluginError

    @dc.dataclass
    class StoredPd:
        kp: List[float] = dc.field(default_factory=lambda: [20.0])
        kd: List[float] = dc.field(default_factory=lambda: [1.0])

    def build(cfg, model):
        return build_motor_pd(MotorPd(kp=cfg.kp, kd=cfg.kd), model)

    S = StorageFunction(lambda built, ctx: built.plant.energy(ctx), port="link_velocity")
    with pytest.raises(PluginError, match=r"^register_controller: StoredPd: storage 1.0 is not"):
        ej_drake.register_controller(StoredPd, build, storage=1.0)
    assert StoredPd not in clean_registry.controller_types()  # nothing registered
    ej_drake.register_controller(StoredPd, build, storage=S)
    assert STORAGE_FUNCTIONS[StoredPd] is S
    path = tmp_path / "s.yaml"
    path.write_text(
        "robot: single_joint\ntrajectory: !Hold {positions: [0.3]}\n"
        "controller: !StoredPd {kp: [30.0]}\nduration: 0.1\n"
    )
    built = build_scenario(load_scenario(path))
    assert storage_for(built) is S
