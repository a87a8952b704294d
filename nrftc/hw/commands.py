"""``nrftc serve-plant`` and ``nrftc hw run``: their options and handlers (registered by :mod:`nrftc.cli`).

The ``--plugin`` files are loaded by :func:`nrftc.cli.main` before a handler runs (as for every command).
Bad options are one line on stderr and exit 2; a loop that safe-stops exits 1 (``run.json`` ``failed``);
SIGINT/SIGTERM exit 130/143 after the safe stop with every file written (``interrupted``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..core.exceptions import EXIT_BAD_INPUT, EXIT_RUN_FAILED

_SET_HELP = "override a config value (repeatable), e.g. --set sim.dt=0.0005"


def add_parsers(sub: Any) -> None:
    """Add ``serve-plant`` and ``hw`` (with ``hw run``) to the ``nrftc`` subcommands ``sub``."""
    s = sub.add_parser("serve-plant", help="serve a config's plant on UDP, paced at the wall clock (docs/hardware.md)")
    s.add_argument("config", help="experiment YAML (its plant, start state, sim.dt and control_dt)")
    s.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1; another needs "
                   "--allow-remote)")  # fmt: skip
    s.add_argument(
        "--allow-remote",
        action="store_true",
        help="let --host be a non-loopback address: the protocol is not authenticated, anyone who can read its "
        "datagrams can drive the plant (docs/hardware.md)",
    )
    s.add_argument("--port", type=int, default=0, help="UDP port (default 0: any free port, printed on stdout)")
    s.add_argument("--realtime", action="store_true", help="ask for SCHED_FIFO (needs the privilege; else a warning)")
    _fault_args(s)
    s.add_argument("--sessions", type=int, help="exit after this many sessions (default: serve until stopped)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=_SET_HELP)

    h = sub.add_parser("hw", help="run controllers on a robot through the real-time loop")
    hs = h.add_subparsers(dest="hw_command", metavar="HW_COMMAND", parser_class=backend_help_parser(type(h)))
    r = hs.add_parser("run", help="an experiment's controllers on a robot, into a run directory")
    r.add_argument("config", help="experiment YAML (e.g. configs/paper_table2.yaml)")
    r.add_argument(
        "--backend",
        default="loopback",
        metavar="NAME",
        help="the robot: loopback (an `nrftc serve-plant` process, default), sim (the config's plant in this "
        "process, paced by the loop), ur (a UR e-Series arm, ur_rtde), franka (a Franka FR3 / Panda, pylibfranka), "
        "or one a --plugin file registers (nrftc.hw.robots.register_robot); `nrftc hw run --backend NAME --help` "
        "adds that robot's requirements",
    )
    r.add_argument(
        "--robot-ip",
        metavar="ADDR",
        help="the arm controller's address (an IPv4/IPv6 literal or a host name): required by --backend ur and "
        "franka, refused by the others",
    )
    r.add_argument("--duration", type=float, help="seconds of loop per controller (default: the config's sim.T)")
    r.add_argument("--controller", metavar="NAME", help="run only this controller (default: every one, in order)")
    r.add_argument("--connect", metavar="HOST:PORT", help="a running `nrftc serve-plant` (default: start one)")
    r.add_argument("--allow-remote", action="store_true", help="let --connect name a non-loopback address")
    r.add_argument("--out", help="run directory (default runs/<name>-<timestamp>)")
    r.add_argument("--force", action="store_true", help="write into an existing run directory")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=_SET_HELP)
    r.add_argument("--no-html", action="store_true", help="do not write playback.html")
    r.add_argument("--no-figures", action="store_true", help="do not write figures/ (nrftc run's, from the loop's log)")
    r.add_argument("--no-compare-sim", action="store_true", help="do not simulate each controller for comparison")
    r.add_argument("--abort-after", type=int, default=20, help="consecutive missed deadlines that abort (default 20)")
    r.add_argument("--timeout-ms", type=float, default=10.0, help="plant silence that safe-stops [ms] (default 10)")
    r.add_argument("--rate", type=float, default=1000.0, help="torque-rate limit [N m/s] (default 1000: 1 N m/ms)")
    r.add_argument("--lowpass-hz", type=float, help="first-order low-pass of the torque [Hz] (default off)")
    r.add_argument("--damping", type=float, default=5.0, help="the safe stop's damping D [N m s/rad] (default 5)")
    r.add_argument("--quiet", action="store_true", help="print only errors and the run directory")
    r.add_argument(
        "--realtime",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="SCHED_FIFO for the loop (while it runs) and the plant process it starts, as libfranka asks for by "
        "default; refused without the privilege (a warning, normal priority). --no-realtime: never ask",
    )
    _fault_args(r, "passed to the plant process it starts: ")


def backend_help_parser(base: type[argparse.ArgumentParser]) -> type[argparse.ArgumentParser]:
    """``hw run``'s parser class: a subclass of ``base`` whose help, when the command line names ``--backend NAME``
    (before or after ``--help``), ends with that robot's own section (:meth:`~nrftc.hw.robots.RobotPlugin.describe`:
    its requirements, what it has and has not been tested on)."""

    class BackendHelpParser(base):  # type: ignore[misc, valid-type]
        backend_hint: str | None = None

        def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
            """Note the ``--backend`` of ``args`` (default ``sys.argv[1:]``) for the help, then parse as ``base``."""
            self.backend_hint = _backend_named(list(sys.argv[1:] if args is None else args))
            return super().parse_known_args(args, namespace)

        def format_help(self) -> str:
            """The general help, then the named robot's section."""
            text = super().format_help()
            name = self.backend_hint
            if name is None:
                return text
            from .robots import ROBOTS

            if name not in ROBOTS:
                known = sorted(ROBOTS)
                return text + (f"\n--backend {name}: no built-in robot of that name (built-in: {known}; a --plugin "
                               "file's robots are known once it is loaded, when the command runs)\n")  # fmt: skip
            return text + f"\n{ROBOTS[name].describe()}\n"

    return BackendHelpParser


def _backend_named(argv: list[str]) -> str | None:
    """The last ``--backend NAME`` / ``--backend=NAME`` before ``--`` in ``argv``, or None."""
    name = None
    for i, a in enumerate(argv):
        if a == "--":
            break
        if a == "--backend" and i + 1 < len(argv):
            name = argv[i + 1]
        elif a.startswith("--backend="):
            name = a.partition("=")[2]
    return name


def _fault_args(p: Any, prefix: str = "") -> None:
    from ..core.plugin import add_plugin_arg

    add_plugin_arg(p)
    p.add_argument("--drop", type=float, default=0.0, help=f"{prefix}drop each datagram with this probability")
    p.add_argument("--delay-ms", type=float, default=0.0, help=f"{prefix}delay every state by this many ms")
    p.add_argument("--seed", type=int, default=0, help=f"{prefix}the fault injector's seed (default 0)")
    p.add_argument("--watchdog-ms", type=float, default=50.0, help=f"{prefix}the plant's watchdog [ms] (default 50)")


def _bad(msg: str) -> int:
    print(f"nrftc: error: {msg}", file=sys.stderr)
    return EXIT_BAD_INPUT


def cmd_serve_plant(args: Any) -> int:
    """``nrftc serve-plant``: serve until SIGINT/SIGTERM (or ``--sessions``)."""
    from ..experiment.config import load_experiment
    from .plant_server import FaultSettings, serve_plant
    from .wire import check_host

    try:
        check_host(args.host, args.allow_remote)
        faults = FaultSettings(args.drop, args.delay_ms, args.seed, args.watchdog_ms / 1e3)
    except ValueError as err:
        return _bad(str(err))
    if not 0 <= args.port < 65536:
        return _bad(f"--port {args.port}: expected 0..65535")
    if args.sessions is not None and args.sessions < 1:
        return _bad(f"--sessions {args.sessions}: expected at least 1")
    exp = load_experiment(args.config, args.set)
    try:
        return serve_plant(exp, args.host, args.port, faults, args.realtime, args.sessions, args.allow_remote)
    except OSError as err:
        return _bad(f"--host {args.host} --port {args.port}: cannot listen ({err.strerror or err})")


def cmd_hw(args: Any) -> int:
    """``nrftc hw run``: the loop into a run directory; the exit code from the manifest's status."""
    from ..output.manifest import exit_code
    from ..simulation.port import RobotSilent
    from .loop import LoopSettings
    from .run import hw_run
    from .safety import SafetyLimits
    from .wire import ProtocolError, parse_address

    if args.hw_command != "run":
        return _bad("expected `nrftc hw run CONFIG` (see `nrftc hw run --help`)")
    try:
        connect = None if args.connect is None else parse_address(args.connect, args.allow_remote)
        limits = SafetyLimits(rate=args.rate, lowpass_hz=args.lowpass_hz, damping=args.damping)
        settings = LoopSettings(abort_after=args.abort_after)
        if args.duration is not None and not args.duration > 0:
            raise ValueError(f"--duration {args.duration!r}: expected a number of seconds > 0")
        if not args.timeout_ms > 0:
            raise ValueError(f"--timeout-ms {args.timeout_ms!r}: expected a number > 0")
        from .plant_server import FaultSettings

        FaultSettings(args.drop, args.delay_ms, args.seed, args.watchdog_ms / 1e3)  # checked here, used by the plant
    except ValueError as err:
        return _bad(str(err))
    plant_args = ["--drop", repr(args.drop), "--delay-ms", repr(args.delay_ms), "--seed", str(args.seed)]
    plant_args += ["--watchdog-ms", repr(args.watchdog_ms)]
    for f in args.plugin:
        plant_args += ["--plugin", str(Path(f).resolve())]
    echo = (lambda msg: None) if args.quiet else (lambda msg: print(msg, flush=True))
    try:
        result = hw_run(
            args.config, controller=args.controller, duration=args.duration, connect=connect, out_dir=args.out,
            overrides=args.set, force=args.force, html=not args.no_html,
            figures=False if args.no_figures else None, limits=limits, settings=settings,
            plant_args=plant_args, compare_sim=not args.no_compare_sim, timeout=args.timeout_ms / 1e3,
            realtime=args.realtime, echo=echo, backend=args.backend, robot_ip=args.robot_ip,
        )  # fmt: skip
    except (RobotSilent, ProtocolError, RuntimeError) as err:
        print(f"nrftc: error: {err}", file=sys.stderr)
        return EXIT_RUN_FAILED
    print(f"results: {result.run_dir} ({result.status}{': ' + result.message if result.message else ''})")
    return exit_code(result.status)


__all__ = ["add_parsers", "backend_help_parser", "cmd_hw", "cmd_serve_plant"]
