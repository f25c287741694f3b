"""The ``ej-drake robot``, ``control`` and ``replay`` commands (docs/hardware.md);
:func:`add_commands` registers them with the ``ej-drake`` parser."""

from __future__ import annotations

import math
import signal
from pathlib import Path


def _interruptible() -> None:
    """Ctrl-C and SIGTERM raise KeyboardInterrupt (also in a process started in the
    background, where SIGINT starts out ignored): the commands then end in their
    safe law, print their statistics and exit 0."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)


def cmd_robot(args) -> int:
    from ej_drake.hardware.robot_server import Faults, RobotServer
    from ej_drake.scenario import load_scenario

    _interruptible()
    loaded = load_scenario(args.file)
    faults = Faults(
        drop_status=args.drop_status,
        delay_status=args.delay_status,
        delay_s=args.delay_ms * 1e-3,
        drop_commands=args.drop_commands,
        cut_commands=args.cut_commands,
        noise_position=args.noise[0] if args.noise else 0.0,
        noise_velocity=args.noise[1] if args.noise else 0.0,
        torque_offset=args.torque_offset,
        payload_mass=args.payload,
        seed=args.seed,
    )
    server = RobotServer(
        loaded,
        url=args.lcm or "",
        lockstep=args.lockstep,
        duration=math.inf if args.duration is None else args.duration,
        faults=faults,
        out=Path(args.out) if args.out else None,
        idle_timeout=args.idle_timeout,
        priority=args.rt_priority,
    )
    print(
        f"ej-drake robot: {loaded.name} ({'lockstep' if args.lockstep else 'real time'}, "
        f"{1 / loaded.scenario.control_period:.0f} Hz) on {server.bus_url}",
        flush=True,
    )
    return server.run()


def cmd_control(args) -> int:
    from ej_drake.hardware.control import control
    from ej_drake.outputs import staged_output
    from ej_drake.scenario import load_scenario
    from ej_drake.scenario.schema import check_duration

    _interruptible()
    loaded = load_scenario(args.file)
    if args.duration is not None:
        check_duration(args.duration, loaded.scenario.log_period, loaded.path, key="--duration")
    out = Path(args.out) if args.out else Path("results") / "control" / loaded.name
    with staged_output(out) as tmp:
        code, message, summary, metrics, timing = control(
            loaded,
            tmp,
            url=args.lcm or "",
            duration=args.duration,
            lockstep=args.lockstep,
            replay=not args.no_replay,
            priority=args.rt_priority,
        )
    print(timing.line(), flush=True)
    err = f", max error norm {metrics['max_error_norm']:.3e} rad" if metrics else ""
    if code:
        print(f"ej-drake: error: {message}{err} -> {out}", flush=True)
    else:
        print(f"{loaded.name}: {message}{err} -> {out}", flush=True)
    return code


def cmd_replay(args) -> int:
    from ej_drake.hardware.recording import read_header, runlog_from_lcm, write_recorded_run
    from ej_drake.hardware.stand_in import LcmStandIn
    from ej_drake.hardware.timing import write_timing
    from ej_drake.outputs import staged_output
    from ej_drake.scenario import load_scenario
    from ej_drake.scenario.driver import Lcm
    from ej_drake.scenario.robots import scenario_robots

    path = Path(args.log)
    if not path.is_file():
        from ej_drake.errors import MissingFileError

        raise MissingFileError("no such LCM log", file=path, allowed="a run.lcmlog")
    scenario = args.scenario or read_header(path, args.prefix)
    if scenario is None:
        from ej_drake.errors import ScenarioError

        raise ScenarioError(
            "names no scenario (no RUN event)", file=path, key="--scenario", allowed="a scenario"
        )
    loaded = load_scenario(scenario)
    robot, _ = scenario_robots(loaded)
    layout = LcmStandIn(robot, discrete=False).layout
    driver = loaded.scenario.driver or Lcm()
    prefix = args.prefix or driver.channel_prefix
    out = Path(args.out)
    with staged_output(out) as tmp:
        log, timing = runlog_from_lcm(
            path,
            layout,
            loaded.scenario.control_period,
            float(loaded.scenario.simulator.start_time),
            prefix,
        )
        metrics = write_recorded_run(log, loaded, robot, tmp, replay=not args.no_replay)
        write_timing(timing, tmp, title=loaded.name)
    print(
        f"{loaded.name}: {len(log.t)} samples from {path}, max error norm "
        f"{metrics['max_error_norm']:.3e} rad -> {out}",
        flush=True,
    )
    return 0


def _priority_option(parser) -> None:
    from ej_drake.hardware.realtime import PRIORITY

    parser.add_argument(
        "--rt-priority",
        type=int,
        default=PRIORITY,
        metavar="P",
        help=f"real time: run the loop under SCHED_FIFO at this priority (default {PRIORITY}; "
        "0: normal scheduling; without the permission it stays normal and says so)",
    )


def add_commands(sub) -> None:
    """Add ``robot``, ``control`` and ``replay`` to the ``ej-drake`` subparsers."""
    lcm_help = "LCM URL (default: the scenario's driver.url, else Drake's default bus)"
    pr = sub.add_parser(
        "robot",
        help="the simulated robot server: the scenario's plant over LCM",
        description="Serve the scenario's plant as a robot driver over LCM "
        "(docs/hardware.md): a status every control period, the latest command applied.",
    )
    pr.add_argument("file", help="scenario YAML (a path, or a shipped scenario's name)")
    pr.add_argument("--lcm", default=None, metavar="URL", help=lcm_help)
    pr.add_argument(
        "--lockstep",
        action="store_true",
        help="advance exactly one control period per command received (deterministic)",
    )
    pr.add_argument("--duration", type=float, default=None, help="stop after this robot time (s)")
    pr.add_argument("--out", default=None, help="write robot.json and the true run.npz here")
    pr.add_argument("--drop-status", type=float, default=0.0, metavar="P", help="fault")
    pr.add_argument("--delay-status", type=float, default=0.0, metavar="P", help="fault")
    pr.add_argument("--delay-ms", type=float, default=5.0, help="the delay (default 5 ms)")
    pr.add_argument("--drop-commands", type=float, default=0.0, metavar="P", help="fault")
    pr.add_argument(
        "--cut-commands",
        type=int,
        default=None,
        metavar="N",
        help="fault: after N commands applied, lose every command (the watchdog trips)",
    )
    pr.add_argument(
        "--noise",
        type=float,
        nargs=2,
        default=None,
        metavar=("POS", "VEL"),
        help="fault: extra sensor noise std (rad, rad/s)",
    )
    pr.add_argument(
        "--torque-offset", type=float, default=0.0, metavar="NM", help="fault: sensor offset"
    )
    pr.add_argument(
        "--payload", type=float, default=0.0, metavar="KG", help="fault: a mass on the last link"
    )
    pr.add_argument("--seed", type=int, default=1, help="seed of the faults' randomness")
    pr.add_argument(
        "--idle-timeout",
        type=float,
        default=300.0,
        help="lockstep: exit 1 after this long without a command (s)",
    )
    _priority_option(pr)
    pr.set_defaults(func=cmd_robot)
    pc = sub.add_parser(
        "control",
        help="drive a robot over LCM with the scenario's controller",
        description="The scenario's trajectory, controller, estimator and observer "
        "over LCM (docs/hardware.md); writes run.lcmlog, timing.json and the files of "
        "ej-drake run. Exit 0 done or Ctrl-C (safe law sent); 1 stopped for safety "
        "(watchdog, a limit); 2 a robot that does not match the scenario.",
    )
    pc.add_argument("file", help="scenario YAML (a path, or a shipped scenario's name)")
    pc.add_argument("--lcm", default=None, metavar="URL", help=lcm_help)
    pc.add_argument("--duration", type=float, default=None, help="run length (s)")
    pc.add_argument("--out", default=None, help="output folder (default results/control/NAME)")
    pc.add_argument(
        "--lockstep",
        action="store_true",
        help="the robot runs --lockstep: wait up to 300 s per status instead of the watchdog",
    )
    pc.add_argument("--no-replay", action="store_true", help="no replay.html")
    _priority_option(pc)
    pc.set_defaults(func=cmd_control)
    pp = sub.add_parser(
        "replay",
        help="the files of a run from an LCM log in the driver contract's format",
    )
    pp.add_argument("log", help="an LCM log (run.lcmlog of ej-drake control, or lcm-logger's)")
    pp.add_argument("--out", required=True, help="output folder")
    pp.add_argument("--scenario", default=None, help="default: the scenario the log names")
    pp.add_argument("--prefix", default="EJ_", help="channel prefix (default EJ_)")
    pp.add_argument("--no-replay", action="store_true", help="no replay.html")
    pp.set_defaults(func=cmd_replay)
