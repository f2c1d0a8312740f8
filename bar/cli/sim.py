"""``bar sim [CONFIG]``: the whole stack on a simulated robot, headless, faster than real time.

The default script is :data:`SIM_SCRIPT` when the robot file has a ``policy_runner`` with a
policy — through START_REMOTE with that runner in a second process, then START_LOCOMOTION
— and the operator's usual session (:data:`bar.runtime.session.DEFAULT_SCRIPT`) otherwise.
The run prints a progress bar, then a table:
each transition with its time and cause, time in each mode, the standby pose error at
finish, safety events, control overruns, the real-time factor.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from bar.cli.args import positive_seconds
from bar.cli.console import Console, console_for, log_to
from bar.cli.outputs import check_output
from bar.cli.stops import STOPS, exit_code, signal_name
from bar.cli.validate import DEFAULT_CONFIG
from bar.cli.viewer_keys import ViewerKeys
from bar.errors import BarError
from bar.hardware import MujocoHardware, SimulatedHardware
from bar.hardware.base import WatchesFloatingBase
from bar.hardware.mujoco_base import format_base, release_markers
from bar.introspect.server import IntrospectionServer
from bar.record import McapRecorder, plot_recording
from bar.record.live import LiveServer
from bar.ros2.bridge import start_ros2
from bar.runtime import ControlLoop, build_stack
from bar.runtime.lockstep import WAIT_S
from bar.runtime.piano_session import piano_script
from bar.runtime.remote_runner import MODES as RUNNER_MODES
from bar.runtime.remote_runner import RemoteRunner, start_remote_runner
from bar.runtime.script import ScriptEvent, parse_script
from bar.runtime.session import DEFAULT_SCRIPT, SessionSummary, run_session
from bar.transport.zenoh_bridge import ZenohBridge
from bar.validation import load_validated

SIM_SCRIPT = ("1.0:damp,2.0:load,6.5:start_remote,10.5:damp,11.5:load,16.0:start_locomotion,"
              "20.0:damp,21.0:quit")
"""bar sim's default: LOAD, START_REMOTE (a runner in a second process), back through DAMP
and LOAD, START_LOCOMOTION (the same policy in-process), DAMP, QUIT."""


class ViewerUnavailable(BarError):
    """``--viewer`` where MuJoCo's viewer cannot open a window."""


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("sim", help="run the whole stack on the simulated robot")
    p.add_argument("config", nargs="?", default=DEFAULT_CONFIG)
    p.add_argument("--duration", type=positive_seconds, metavar="S",
                   help="sim seconds to run (default: until the script is done and quit)")
    p.add_argument("--script", default=None,
                   help=f'timed actions, e.g. "1.0:damp,2.0:load,3.0:fault:tilt" (default '
                        f'"{SIM_SCRIPT}" with a policy_runner, else "{DEFAULT_SCRIPT}")')
    p.add_argument("--runner", choices=("auto", *RUNNER_MODES), default="auto",
                   help="the policy runner for START_REMOTE: a second process over Zenoh "
                        "(process), inside bar sim (inprocess), or none; auto = process when "
                        "the script starts remote, else none")
    p.add_argument("--runner-timeout", type=positive_seconds, default=WAIT_S, metavar="S",
                   help="wall seconds the lockstep waits for one answer of a runner process "
                        f"before the run ends with an error (default {WAIT_S:g})")
    p.add_argument("--runner-start", choices=("background", "upfront"), default="background",
                   help="start the runner process while the session's first seconds run, the "
                        "simulation waiting for it only where it is needed (background, the "
                        "default), or wait for it before the session begins (upfront)")
    p.add_argument("--realtime", action="store_true", help="pace the run to the wall clock")
    p.add_argument("--viewer", action="store_true",
                   help="show MuJoCo's viewer; its key 9 releases the support")
    p.add_argument("--record", metavar="FILE.mcap",
                   help="record to MCAP: ROS 2 types, /tf and the 3D scene (with bar[ros2] and "
                        "bar[live]; docs/ros2.md), bar's JSON for the rest")
    p.add_argument("--record-ros2", metavar="FILE.mcap", help="deprecated: --record")
    p.add_argument("--plot", metavar="FILE.png", help="plot joints and modes at the end")
    p.add_argument("--summary", metavar="FILE.json", help="write the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--transport", action="store_true",
                   help="open the robot file's Zenoh transport, so bar mode, bar status, bar "
                        "controllers, bar hardware and bar topic reach this run")
    p.add_argument("--live", action="store_true",
                   help="serve the run to Foxglove over WebSocket (needs bar[live]; docs/ros2.md)")
    p.add_argument("--live-port", type=int, default=8765, metavar="PORT",
                   help="the Foxglove server's port on 127.0.0.1 (default 8765; 0: any free)")
    p.add_argument("--ros2", action="store_true",
                   help="put the stack on the ROS 2 graph (needs bar[ros2]; docs/ros2.md)")
    p.set_defaults(run=run)


def _progress(enabled: bool, err: Console) -> Any:
    tty = sys.stderr.isatty()
    last = [-1]

    def show(t: float, end: float, state: str) -> None:
        frac = min(1.0, t / end) if end > 0 else 1.0
        step = int(frac * 20)
        if not tty and step == last[0]:
            return
        last[0] = step
        bar = "#" * step + "." * (20 - step)
        line = f"[{bar}] {t:6.2f}/{end:.2f} s  {state:<12}"
        err.say(("\r" + line) if tty else line, end="" if tty else "\n")

    return show if enabled else None


def _open_viewer(hardware: Any, keys: ViewerKeys | None = None) -> Any:
    if not isinstance(hardware, MujocoHardware):
        raise ViewerUnavailable("--viewer needs MuJoCo hardware (hardware.type: mujoco)")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ViewerUnavailable(
            "--viewer needs a display, and none was found (DISPLAY is not set); run headless "
            "without --viewer, or use --record FILE.mcap / --plot FILE.png to see the run"
        )
    try:
        import mujoco.viewer

        viewer = mujoco.viewer.launch_passive(hardware.model, hardware.data, key_callback=keys)
    except Exception as exc:
        raise ViewerUnavailable(f"MuJoCo's viewer could not open a window: {exc}") from None
    hardware.viewer = viewer
    return viewer


def format_summary(summary: SessionSummary) -> str:
    """The end-of-run table."""
    lines = ["", "transitions:"]
    lines.append(f"  {'t (s)':>8}  {'from':<12} {'to':<12} {'event':<18} cause")
    for tr in summary.transitions:
        lines.append(f"  {tr['t']:8.3f}  {tr['from']:<12} {tr['to']:<12} {tr['event']:<18} "
                     f"{tr['cause']}")
    refused = [s for s in summary.script if "refused" in s["result"]]
    for s in refused:
        lines.append(f"  {s['t']:8.3f}  {s['result']}")
    lines.append("time in each mode:")
    for mode, secs in summary.time_in_mode_s.items():
        lines.append(f"  {mode:<14} {secs:8.3f} s")
    err = summary.standby_pose_error_rad
    pose = f"{err:.4f} rad (max over joints)" if err is not None else "standby did not finish"
    lines.append(f"standby pose error at finish: {pose}")
    lines.append(f"safety events: {len(summary.safety_events)}")
    for ev in summary.safety_events:
        lines.append(f"  {ev['t']:8.3f}  {ev['message']}")
    if summary.fallbacks:
        lines.append(f"controller fallbacks: {len(summary.fallbacks)}")
        for fb in summary.fallbacks:
            lines.append(f"  {fb['t']:8.3f}  {fb['failed']} → {fb['activated']}: {fb['reason']}")
    remote = summary.extra.get("remote_runner")
    if remote:
        lines.append(f"remote policy runner: {remote['mode']} — {remote['note']}")
        if "commands_accepted" in remote:
            lines.append(f"  commands accepted {remote['commands_accepted']}, rejected "
                         f"{remote['commands_rejected']}, fresh → stale {remote['stale_events']}")
        if "lockstep" in remote:
            ls = remote["lockstep"]
            lines.append(f"  lockstep: waited {ls['waits']}× for the runner "
                         f"({ls['wall_waiting_s']:.3f} s of wall time), sent the state again "
                         f"{ls.get('resends', 0)}×, {ls['timeouts']} timeouts")
        up = remote.get("came_up_after_s")
        if "started_in_background" in remote:
            came = f"came up {up:.2f} s after it was started" if up is not None else \
                "never came up"
            how = "in the background" if remote["started_in_background"] else "before the session"
            lines.append(f"  runner process started {how}; {came}; the simulation waited "
                         f"{remote.get('lockstep', {}).get('start_wait_s', 0.0):.3f} s for it")
    if summary.base:
        lines.append(format_base(summary.base))
    piano = summary.piano
    if piano:
        def fmt(v: float | None) -> str:
            return "n/a" if v is None else f"{v:.3f}"

        lines.append(f"piano: F1 {fmt(piano['f1'])} (precision {fmt(piano['precision'])}, "
                     f"recall {fmt(piano['recall'])}) over {piano['steps']} steps; "
                     f"{piano['keys_pressed']} key presses, {piano['notes_in_song']} notes "
                     "in the song")
    lines.append(f"control overruns: {summary.control_overruns}")
    pacing = summary.extra.get("pacing")
    if pacing:
        lines.append(f"period jitter: p50 {pacing['jitter_p50_us']:.0f} µs, "
                     f"p99 {pacing['jitter_p99_us']:.0f} µs, max {pacing['jitter_max_us']:.0f} µs")
    lines.append(f"final state: {summary.final_state}")
    lines.append(f"sim time {summary.sim_time_s:.3f} s, wall time {summary.wall_time_s:.3f} s, "
                 f"real-time factor {summary.real_time_factor:.1f}× at {summary.update_rate:g} Hz")
    if summary.interrupted:
        by = summary.stopped_by or "SIGINT"
        lines.append(f"interrupted ({'Ctrl-C' if by == 'SIGINT' else by}): the run ended early")
    if summary.mode_manager_failure:
        lines.append(f"mode manager failed: {summary.mode_manager_failure}")
    if summary.error:
        lines.append(f"error: {summary.error}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Check the outputs, validate, build, run the script, report.

    From the recording's creation to the last file written, signals are cooperative
    (:mod:`bar.cli.stops`): a signal ends the run between two ticks, the runner is stopped,
    the recording and the summary are written whole, and the status is 128 + the signal.
    A second signal is deferred until they are; it skips only the plot.
    """
    if args.record_ros2:
        if args.record and args.record != args.record_ros2:
            raise BarError("--record-ros2 is --record (deprecated): give one of them")
        args.record = args.record_ros2
    for path, what in ((args.record, "recording"), (args.plot, "plot"),
                       (args.summary, "summary")):
        if path:
            check_output(path, what)
    report = load_validated(args.config)
    text = args.script
    if text is None:
        runner_spec = report.loaded.config.policy_runner
        text = SIM_SCRIPT if runner_spec is not None and runner_spec.policy else DEFAULT_SCRIPT
        text = piano_script(report.loaded) or text  # a piano runner: the song's length
    script = parse_script(text)
    stack = build_stack(report.loaded, chart=report.chart)
    if not isinstance(stack.hardware, SimulatedHardware):
        raise BarError(f"bar sim needs simulated hardware; {args.config} has "
                       f"hardware.type {report.loaded.config.hardware.type!r} (use bar run)")
    loop = ControlLoop(stack)
    if args.viewer:
        keys = ViewerKeys(stack.hardware)  # 9 releases the support (bar/cli/viewer_keys.py)
        viewer = _open_viewer(stack.hardware, keys)
        loop.after_write.append(keys.after_write)
        loop.after_write.append(lambda t: viewer.sync() if viewer.is_running() else None)
    out, err = console_for(sys.stdout), console_for(sys.stderr)
    try:
        with log_to(err), STOPS.cooperative(
                note=err.note, shielding="the recording and the summary are written"):
            return _run(args, script, loop, out, err, report.loaded.config.transport)
    finally:
        out.close()
        trouble = out.trouble("bar sim: stdout")
        if trouble:
            err.say(trouble)
        err.close()


def _run(args: argparse.Namespace, script: list[ScriptEvent], loop: ControlLoop,
         out: Console, err: Console, transport: Any) -> int:
    stack = loop.stack
    temp_dir = None
    record_path = args.record
    if args.plot and not record_path:
        temp_dir = tempfile.TemporaryDirectory(prefix="bar-sim-")
        record_path = str(Path(temp_dir.name) / "run.mcap")
    # A writer process encodes beside the physics; a full ring waits (lockstep: no loss).
    recorder = McapRecorder(record_path, loop, writer="process", full="wait") \
        if record_path else None
    if recorder is not None and args.record:
        for note in recorder.notes:
            err.say(f"bar sim: note: {note}")
    if args.record_ros2:
        err.say("bar sim: note: --record-ros2 is deprecated; --record writes ROS 2 types")
    hardware = loop.stack.hardware

    def diverged() -> str:  # and a runner that did not answer within --runner-timeout
        sim = hardware.diverged if isinstance(hardware, WatchesFloatingBase) else ""
        return sim or (remote_runner.error if remote_runner is not None else "")

    def stopped_by() -> str:
        first = STOPS.first
        return signal_name(first) if first is not None else ""

    runner_mode = args.runner
    if runner_mode == "auto":
        remote = any(e.action == "intent" and e.arg == "start_remote" for e in script)
        runner_mode = "process" if remote else "none"
    remote_runner: RemoteRunner | None = None
    ros2 = None
    own_bridge = introspection = live = None
    try:
        ros2 = start_ros2(stack, args.ros2)
        if args.live:
            live = LiveServer(loop, port=args.live_port).open()
            if not args.quiet:
                err.say(f"bar sim: Foxglove live view on {live.url}")
        if runner_mode != "none" or args.runner == "none":
            remote_runner = start_remote_runner(loop, args.config, runner_mode,
                                                cancelled=STOPS.requested,
                                                wait_s=args.runner_timeout,
                                                background=args.runner_start == "background")
            if remote_runner.mode != runner_mode and not args.quiet:
                err.say(f"bar sim: {remote_runner.note}")
        bridge = remote_runner.bridge if remote_runner is not None else None
        if bridge is None and args.transport:
            own_bridge = bridge = ZenohBridge.for_stack(stack.bus, transport).open()
        if bridge is not None:
            introspection = IntrospectionServer(loop, bridge.session, bridge.prefix).open()
        summary = run_session(loop, script, args.duration, args.realtime,
                              _progress(not args.quiet, err), stop_check=diverged,
                              interrupt=stopped_by)
    finally:
        if live is not None:
            live.close()
        if introspection is not None:
            introspection.close()
        if own_bridge is not None:
            own_bridge.close()
        if ros2 is not None:
            ros2.close()
        if remote_runner is not None:
            remote_runner.close()
        if recorder is not None:
            recorder.close()
        loop.stop()
    if STOPS.requested() and not summary.stopped_by:  # the signal came after the last tick
        summary.interrupted, summary.stopped_by = True, stopped_by()
    if remote_runner is not None:
        summary.extra["remote_runner"] = remote_runner.summary(loop)
    if isinstance(hardware, WatchesFloatingBase) and (base := hardware.base_summary()) is not None:
        summary.base = base
    if not args.quiet:
        err.say("")
    out.say(format_summary(summary))
    failures: list[str] = []
    if recorder is not None and recorder.error:
        failures.append(recorder.error)
    elif args.record:
        out.say(f"recording: {args.record} ({recorder.messages if recorder else 0} messages)")
    if args.summary:
        written = _write_summary(Path(args.summary), summary)
        if written:
            failures.append(written)
        else:
            out.say(f"summary: {args.summary}")
    STOPS.act_on_second()  # the recording and the summary are whole; skip only the plot
    if args.plot and record_path:
        if recorder is not None and recorder.error:
            failures.append(f"no plot {args.plot}: the recording it is drawn from failed")
        else:
            try:
                plot_recording(record_path, args.plot,
                               markers=release_markers(summary.base))
                out.say(f"plot: {args.plot}")
            except BarError as exc:
                failures.append(str(exc))
    if temp_dir is not None:
        temp_dir.cleanup()
    for failure in failures:
        err.say(f"bar sim: error: {failure}")
    if STOPS.first is not None:
        return exit_code(STOPS.first)
    if summary.interrupted:
        return 130
    return 1 if summary.error or failures else 0


def _write_summary(out: Path, summary: SessionSummary) -> str:
    """Write the JSON summary; the reason it failed, or ''."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with out.open("w") as stream:
            stream.write(json.dumps(summary.as_dict(), indent=2) + "\n")
    except OSError as exc:
        return f"cannot write the summary {out}: {exc.strerror or exc}"
    return ""
