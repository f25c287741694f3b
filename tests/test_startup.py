"""A command's start: importing the package runs no stack inspection, and the float
classes made on first use are the templates' float instantiations."""

import subprocess
import sys

import pytest

PROBE = r"""
import inspect, sys
calls = []
real = inspect.stack
inspect.stack = lambda *a, **k: calls.append(1) or real(*a, **k)
import ej_drake.cli.main, ej_drake.report.reproduce, ej_drake.sweep.driver
import ej_drake.hardware.robot_server
print(len(calls))
"""


def test_importing_the_package_inspects_no_stack():
    """pydrake infers a template's module with inspect.stack() unless it is named; at
    import time that cost about 1 s of every command's start (ej_drake.scalars)."""
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "0", f"inspect.stack() called {out.stdout.strip()} times"


@pytest.mark.parametrize(
    "module, name",
    [
        ("ej_drake.plant", "MotorSide"),
        ("ej_drake.plant.motor_side", "MotorSide"),
        ("ej_drake.plant.transmission", "TransmissionForces"),
        ("ej_drake.controllers.baseline", "MotorPdController"),
        ("ej_drake.controllers.baseline", "ZeroTorqueController"),
        ("ej_drake.controllers.keppler", "KepplerController"),
        ("ej_drake.controllers.ott", "OttComplianceController"),
        ("ej_drake.trajectories", "FilteredStepSource"),
        ("ej_drake.estimation.noise", "NoiseSource"),
    ],
)
def test_a_float_class_is_its_templates_float_instantiation(module, name):
    import importlib

    mod = importlib.import_module(module)
    cls = getattr(mod, name)
    assert cls is getattr(mod, name + "_")[None]
    assert name in getattr(mod, "__all__", [name])
    assert cls.__module__ == getattr(mod, name + "_")._scope.__name__


def test_a_missing_name_is_an_attribute_error_and_dir_lists_the_float_classes():
    import ej_drake.plant

    with pytest.raises(AttributeError, match="'ej_drake.plant' has no attribute 'Nope'"):
        ej_drake.plant.Nope  # noqa: B018
    assert not hasattr(ej_drake.plant, "Nope")
    assert "MotorSide" in dir(ej_drake.plant), (
        "dir() lists the float class (autodoc, tab completion)"
    )


DUMP = r"""
import pickle, sys
from pydrake.autodiffutils import AutoDiffXd
import ej_drake.plant.motor_side as m
sys.stdout.write(pickle.dumps([m.MotorSide, m.MotorSide_[AutoDiffXd]]).hex())
"""
LOAD = r"""
import pickle, sys
from pydrake.autodiffutils import AutoDiffXd
classes = pickle.loads(bytes.fromhex(sys.stdin.read()))
import ej_drake.plant.motor_side as m
print(classes[0] is m.MotorSide_[None], classes[1] is m.MotorSide_[AutoDiffXd])
"""


def test_a_float_class_pickled_in_one_process_loads_in_another():
    """pydrake pickles an instantiation by its mangled name (``MotorSide_𝓣float𝓤``),
    which a fresh process has not made yet: reading it makes the template's
    instantiations (spawned workers, dask)."""
    dumped = subprocess.run(
        [sys.executable, "-c", DUMP], capture_output=True, text=True, timeout=300
    )
    assert dumped.returncode == 0, dumped.stderr[-2000:]
    loaded = subprocess.run(
        [sys.executable, "-c", LOAD],
        input=dumped.stdout,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert loaded.returncode == 0, loaded.stderr[-2000:]
    assert loaded.stdout.split() == ["True", "True"], loaded.stdout
