"""ej_drake.scenario.changes.with_changes: a shipped or user scenario with fields
changed (nested with ``__``), checked like a file, never mutating its input."""

import copy
import shutil

import pytest

from ej_drake.errors import ScenarioError
from ej_drake.scenario import LoadedScenario, load_scenario, scenarios_dir, with_changes


def _same(a, b) -> bool:
    """Field-by-field equality of two scenarios (Drake's SimulatorConfig has no ==,
    its repr lists every field)."""
    return repr(a) == repr(b)


def test_nested_changes_of_a_shipped_name():
    v = with_changes(
        "hand_arm_move",
        duration=2.0,
        controller__kp=[100.0, 200.0, 300.0, 400.0],
        simulator__accuracy=1e-6,
        check__audit_duration=0.5,
    )
    assert isinstance(v, LoadedScenario)
    assert v.path == (scenarios_dir() / "hand_arm_move.yaml").resolve()
    sc = v.scenario
    assert sc.duration == 2.0
    assert sc.controller.kp == [100.0, 200.0, 300.0, 400.0]
    assert sc.simulator.accuracy == 1e-6
    assert sc.check.audit_duration == 0.5
    shipped = load_scenario("hand_arm_move").scenario
    # Everything not named is as in the file (the controller's other gains too).
    assert sc.controller.kd == shipped.controller.kd
    assert type(sc.controller) is type(shipped.controller)
    assert sc.simulator.integration_scheme == shipped.simulator.integration_scheme
    assert sc.simulator.max_step_size == shipped.simulator.max_step_size
    assert sc.trajectory == shipped.trajectory and sc.robot == shipped.robot


def test_input_is_not_mutated_and_the_result_shares_nothing_mutable():
    loaded = load_scenario("giusti_payload_idpb")
    before = copy.deepcopy(loaded.scenario)
    v = with_changes(loaded, payload__mass=2.0, simulator__accuracy=1e-7, controller__lam=[1.0] * 7)
    assert _same(loaded.scenario, before)
    assert loaded.scenario.simulator.accuracy == before.simulator.accuracy
    assert v.scenario.payload.mass == 2.0 and loaded.scenario.payload.mass == 4.0
    assert v.scenario.payload.body == loaded.scenario.payload.body
    for name in ("payload", "controller", "simulator", "trajectory", "initial_offset"):
        assert getattr(v.scenario, name) is not getattr(loaded.scenario, name), name
    # Mutating the result (or the value passed in) leaves the input alone.
    gains = [2.0] * 7
    w = with_changes(loaded, controller__kcb1=gains)
    gains[0] = 99.0
    w.scenario.controller.kcb2[0] = 99.0
    assert w.scenario.controller.kcb1[0] == 2.0
    assert _same(loaded.scenario, before)


def test_a_path_and_a_name_give_the_same_scenario(tmp_path):
    by_name = with_changes("keppler_hold", duration=0.25)
    by_path = with_changes(scenarios_dir() / "keppler_hold.yaml", duration=0.25)
    by_str = with_changes(str(scenarios_dir() / "keppler_hold.yaml"), duration=0.25)
    assert _same(by_name.scenario, by_path.scenario) and _same(by_name.scenario, by_str.scenario)
    assert by_name.path == by_path.path == by_str.path
    # A user file outside the package: its path is kept (relative paths resolve there).
    robot = load_scenario("single_joint_step").scenario.robot
    user = tmp_path / "mine.yaml"
    shutil.copy(scenarios_dir() / "single_joint_step.yaml", user)
    v = with_changes(user, duration=0.5)
    assert v.path == user.resolve() and v.base_dir == tmp_path.resolve()
    assert v.scenario.duration == 0.5 and v.scenario.robot == robot


def test_changes_apply_in_order_and_none_gives_an_equal_copy():
    shipped = load_scenario("hand_arm_move")
    same = with_changes(shipped)
    assert same is not shipped and _same(same.scenario, shipped.scenario)
    assert same.scenario is not shipped.scenario
    pd = copy.deepcopy(shipped.scenario.controller)
    pd.kd = [1.0] * 4
    v = with_changes(shipped, controller=pd, controller__kp=[5.0] * 4)
    assert v.scenario.controller.kd == [1.0] * 4 and v.scenario.controller.kp == [5.0] * 4
    assert pd.kp == shipped.scenario.controller.kp  # the value passed in is not changed


@pytest.mark.parametrize(
    "changes, key",
    [
        ({"duraton": 1.0}, "duraton"),
        ({"controller__kpp": [1.0]}, "controller.kpp"),
        ({"simulator__acuracy": 1e-6}, "simulator.acuracy"),
        ({"duration__x": 1.0}, "duration.x"),
        ({"payload__mass": 1.0}, "payload.mass"),  # hand_arm_move has no payload
    ],
)
def test_unknown_field_is_refused_in_one_line_naming_the_key(changes, key):
    shipped = load_scenario("hand_arm_move")
    before = copy.deepcopy(shipped.scenario)
    with pytest.raises(ScenarioError) as err:
        with_changes(shipped, **changes)
    text = str(err.value)
    assert "\n" not in text
    assert err.value.key == key
    assert text.startswith(f"{shipped.path}: {key}: "), text
    assert _same(shipped.scenario, before)


def test_bad_value_is_refused_like_a_scenario_file():
    with pytest.raises(ScenarioError) as err:
        with_changes("hand_arm_move", simulator__accuracy=-1.0)
    assert err.value.key == "simulator.accuracy" and "\n" not in str(err.value)
    with pytest.raises(ScenarioError) as err:
        with_changes("hand_arm_move", duration=float("nan"))
    assert err.value.key == "duration"
    with pytest.raises(ScenarioError) as err:
        with_changes("no_such_scenario_anywhere", duration=1.0)
    assert "no such scenario file" in str(err.value)
