"""Scenarios: dataclasses loaded from YAML, the one builder, and simulation."""

from ej_drake.scenario.builder import BuiltScenario, build_scenario
from ej_drake.scenario.catalog import scenario_files, scenarios_dir
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.run import RunLog, collect_log, simulate
from ej_drake.scenario.schema import LoadedScenario, Scenario, load_scenario

__all__ = [
    "BuiltScenario",
    "LoadedScenario",
    "RunLog",
    "Scenario",
    "build_scenario",
    "collect_log",
    "load_scenario",
    "scenario_files",
    "scenarios_dir",
    "simulate",
    "with_changes",
]
