"""Meshcat recordings saved as self-contained HTML replays (docs/pydrake_pitfalls.md).

:func:`record_replay` simulates a scenario and writes ``replay.html``: one file
(three.js, the scene and the animation inlined; about 2.2 MB plus about 25 kB per
simulated second) that any browser plays offline.

Exaggeration (``exaggerate`` > 1) is for passive joints whose deflection is too
small to see (Ott's flexible base deflects about 5 mrad). It is visualization
only: the scenario is simulated without Meshcat, exactly as without a replay,
and the logged positions are drawn afterwards by a *separate* MultibodyPlant
that exists only for drawing (:func:`replay_positions`), with every passive
joint's position multiplied by ``exaggerate`` about its spring's rest position 0.
The simulated physics never sees the factor.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

#: Meshcat frame period of the recordings (s); Drake's default.
PUBLISH_PERIOD = 1.0 / 64.0


def make_meshcat(quiet: bool = True):
    """The Meshcat server that offline recordings draw into, blank (no browser is
    opened).

    It is the process's one ``"offline"`` server
    (:func:`ej_drake.viz.meshcat_servers.shared_meshcat`): made on the first call, on
    a free local port, then cleared and reused by every later call, and kept until
    the process exits, because Drake's Meshcat must be destroyed on the thread that
    made it (docs/pydrake_pitfalls.md). Two calls therefore return the *same*
    server: finish with one recording (``save_replay``) before starting the next.
    Main thread only (:class:`~ej_drake.viz.meshcat_servers.MeshcatThreadError`).

    Nobody connects to it, so by default (``quiet``) its "Meshcat listening for
    connections at http://localhost:NNNN" line is not printed when it starts; a
    live session uses :func:`ej_drake.viz.live.start_live_meshcat` instead."""
    from ej_drake.viz.meshcat_servers import OFFLINE, shared_meshcat

    return shared_meshcat(OFFLINE, quiet=quiet)


def save_replay(meshcat, path: Path) -> Path:
    """Write ``meshcat.StaticHtml()`` (one self-contained file) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path


@dataclasses.dataclass
class Replay:
    """A written replay and the run it shows.

    path: the HTML file; size_bytes: its size; log: the run's RunLog (the physics,
    never exaggerated); built: the BuiltScenario that was simulated; exaggerate:
    the factor applied to passive joints in the drawing only; passive_joints: the
    names of those joints (empty if none or exaggerate == 1).
    """

    path: Path
    size_bytes: int
    log: object
    built: object
    exaggerate: float = 1.0
    passive_joints: tuple = ()


def record_replay(
    loaded,
    out_path: Path,
    duration: Optional[float] = None,
    exaggerate: float = 1.0,
    *,
    add_environment: Optional[Callable] = None,
    extra: Optional[Callable] = None,
    controller: Optional[Callable] = None,
    progress: Optional[Callable[[float, float], None]] = None,
    camera: Optional[tuple] = None,
) -> Replay:
    """Simulate ``loaded`` (a LoadedScenario) and write its Meshcat replay.

    Args:
        loaded: the scenario (``ej_drake.scenario.load_scenario``).
        out_path: the HTML file to write (folders are created).
        duration: simulated time (s); default the scenario's.
        exaggerate: factor on passive-joint positions in the drawing (>= 1;
            1 = draw what was simulated). The physics is unchanged.
        add_environment, extra: passed to ``build_scenario`` (bodies added to the
            plant, e.g. an impacting mass, which the replay draws too; extra
            sources or loggers).
        controller: ``model -> System``, the user's own controller instead of the
            scenario's entry (passed to ``build_scenario``).
        progress: ``progress(t, T)`` during the simulation (a ProgressBar's update).
        camera: optional ``(camera_position, target)`` in world coordinates (m).

    With ``exaggerate == 1`` the scenario's own MeshcatVisualizer records the run
    (``build_scenario(meshcat=...)``, as ``ej-drake run --replay``); otherwise the
    run is simulated without Meshcat and redrawn by :func:`replay_positions`.
    """
    from ej_drake.scenario import build_scenario, simulate

    if not np.isfinite(exaggerate) or exaggerate < 1.0:
        raise ValueError(f"exaggerate must be a finite factor >= 1, got {exaggerate}")
    out_path = Path(out_path)
    if exaggerate == 1.0:
        meshcat = make_meshcat()
        _set_camera(meshcat, camera)
        built = build_scenario(
            loaded,
            meshcat=meshcat,
            add_environment=add_environment,
            extra=extra,
            controller=controller,
            duration=duration,
        )
        built.visualizer.StartRecording(False)
        log = simulate(built, duration=duration, progress=progress)
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
        save_replay(meshcat, out_path)
        return Replay(out_path, out_path.stat().st_size, log, built)

    built = build_scenario(
        loaded,
        add_environment=add_environment,
        extra=extra,
        controller=controller,
        duration=duration,
    )
    log, positions = _simulate_with_positions(built, duration, progress)
    add_environment = built.add_environment  # given, or the environment key's
    lay = built.plant.layout
    passive = np.asarray(lay.q_start, int)[np.asarray(lay.passive, int)]
    replay_positions(
        built.plant.robot,
        log.t,
        positions,
        out_path,
        payload=loaded.scenario.payload,
        add_environment=add_environment,
        scale={int(i): exaggerate for i in passive},
        camera=camera,
        reference_plant=built.plant.plant,
    )
    names = tuple(lay.names[i] for i in lay.passive)
    return Replay(out_path, out_path.stat().st_size, log, built, exaggerate, names)


def _simulate_with_positions(built, duration, progress):
    """simulate() that also returns the whole MultibodyPlant's logged positions
    (N, nq: robot and environment bodies)."""
    from ej_drake.scenario import collect_log
    from ej_drake.scenario.run import advance

    _, context, wall = advance(built, duration, progress)
    log = collect_log(built, context, wall)
    nq = built.plant.num_link_positions
    positions = built.log_data("state", context)[1][:, :nq]
    return log, positions


def replay_positions(
    robot,
    t: Sequence[float],
    positions: np.ndarray,
    out_path: Path,
    *,
    payload=None,
    add_environment: Optional[Callable] = None,
    scale: Optional[dict] = None,
    camera: Optional[tuple] = None,
    reference_plant=None,
) -> Path:
    """Draw logged positions into a replay, with a MultibodyPlant used only for drawing.

    Args:
        robot: the robot (a ``Robot`` or a shipped name) that was simulated.
        t: sample times (N,), s.
        positions: (N, nq) positions of the *whole* simulated MultibodyPlant (robot
            and environment bodies, in that plant's order).
        out_path: the HTML file.
        payload, add_environment: as given to the simulated plant, so the drawing
            plant has the same bodies and position order.
        scale: {position index: factor}; drawn q_i = factor * q_i (exaggeration
            about the spring rest position 0).
        camera: optional ``(camera_position, target)``.
        reference_plant: the simulated MultibodyPlant; if given, its position
            names must equal the drawing plant's (checked).
    """
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, SceneGraph
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.systems.rendering import MultibodyPositionToGeometryPose
    from pydrake.trajectories import PiecewisePolynomial

    from ej_drake.robot import add_robot, load_robot

    if not hasattr(robot, "spec"):
        robot = load_robot(robot)
    t = np.asarray(t, float)
    Q = np.array(positions, float, copy=True)
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    plant = MultibodyPlant(0.0)  # drawing only: never simulated
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_robot(plant, robot, payload)
    if add_environment is not None:
        add_environment(plant)
    plant.Finalize()
    if Q.ndim != 2 or Q.shape[1] != plant.num_positions() or Q.shape[0] != t.size:
        raise ValueError(
            f"positions must be ({t.size}, {plant.num_positions()}) for robot '{robot.name}'"
            f"{' with its environment' if add_environment else ''}, got {Q.shape}"
        )
    # The simulated plant may hold rotor bodies after the links (the discrete plant);
    # they are not drawn.
    if reference_plant is not None and list(reference_plant.GetPositionNames())[
        : plant.num_positions()
    ] != list(plant.GetPositionNames()):
        raise ValueError("the drawing plant's positions differ from the simulated plant's")
    for i, factor in (scale or {}).items():
        Q[:, i] *= factor
    if t.size == 1:  # a still picture: hold the one configuration
        t, Q = np.array([t[0], t[0] + PUBLISH_PERIOD]), np.vstack([Q, Q])
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, Q.T)))
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant))
    builder.Connect(source.get_output_port(), to_pose.get_input_port())
    builder.Connect(
        to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id())
    )
    meshcat = make_meshcat()
    _set_camera(meshcat, camera)
    params = MeshcatVisualizerParams()
    params.publish_period = PUBLISH_PERIOD
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_context().SetTime(float(t[0]))
    visualizer.StartRecording(False)
    simulator.Initialize()
    simulator.AdvanceTo(float(t[-1]))
    visualizer.StopRecording()
    visualizer.PublishRecording()
    # MultibodyPositionToGeometryPose keeps a reference to the plant: keep it alive.
    del simulator, diagram, to_pose
    return save_replay(meshcat, Path(out_path))


def _set_camera(meshcat, camera) -> None:
    if camera is not None:
        position, target = camera
        meshcat.SetCameraPose(np.asarray(position, float), np.asarray(target, float))
