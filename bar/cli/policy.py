"""``bar policy inspect|attach|run``: look into a policy file, give it metadata, run it remotely.

* ``inspect FILE.onnx [--config CONFIG]`` — inputs, outputs, the metadata found and which
  key each field came from; with a config, every disagreement with the robot, the
  RLPolicyControllers that use the file and the runner's RemotePolicyController. Exit 1
  when anything disagrees or the metadata is unusable.
* ``attach FILE.onnx --metadata META.yaml -o OUT.onnx`` — write PolicyMetadata (YAML,
  checked with file:line:column errors, and checked against the model's input and output
  sizes) into a policy exported elsewhere.
* ``run CONFIG [--policy FILE.onnx] [--connect ENDPOINT]`` — the out-of-process runner:
  connects to the stack over Zenoh, steps the policy on ``/lite/joint_states``, publishes
  MITCommand to the runner's RemotePolicyController until SIGINT/SIGTERM, then prints
  what it did as JSON.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
from pathlib import Path
from typing import Any

from bar.cli.validate import DEFAULT_CONFIG
from bar.errors import BarError


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``bar policy`` and its subcommands."""
    p = sub.add_parser("policy", help="inspect, attach metadata to, or run an ONNX policy")
    psub = p.add_subparsers(dest="policy_command", required=True, metavar="SUBCOMMAND")
    ins = psub.add_parser("inspect", help="inputs, outputs, metadata; disagreements with a robot")
    ins.add_argument("file", metavar="FILE.onnx")
    ins.add_argument("--config", metavar="CONFIG", help="robot file to check the policy against")
    ins.add_argument("--format", choices=("text", "json"), default="text")
    ins.set_defaults(run=run_inspect)
    att = psub.add_parser("attach", help="write bar's metadata into a policy file")
    att.add_argument("file", metavar="FILE.onnx")
    att.add_argument("--metadata", required=True, metavar="META",
                     help="bar's metadata (YAML), unitree deploy.yaml, or holosoma/mjlab keys "
                          "(JSON or YAML)")
    att.add_argument("--config", metavar="ROBOT.yaml",
                     help="robot file: joint names for deploy.yaml, and checked against")
    att.add_argument("-o", "--output", required=True, metavar="OUT.onnx")
    att.set_defaults(run=run_attach)
    r = psub.add_parser("run", help="run the policy in this process, over Zenoh, for the stack")
    r.add_argument("config", nargs="?", default=DEFAULT_CONFIG)
    r.add_argument("--policy", metavar="FILE.onnx", help="default: policy_runner.policy")
    r.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="the stack's Zenoh endpoint (default: its transport.listen)")
    r.add_argument("--duration", type=float, metavar="S", help="stop after S wall seconds")
    r.add_argument("--summary", metavar="FILE.json", help="also write the summary there")
    r.set_defaults(run=run_run)


# ----------------------------------------------------------------------- inspect
def _inspect(path: Path, config: str | None) -> dict[str, Any]:
    from bar.policy.onnx_model import OnnxPolicyModel, graph_signature
    from bar.policy.readers import read_props
    from bar.policy.terms import static_size

    if not path.is_file():
        raise BarError(f"{path} does not exist")
    try:
        inputs, outputs = graph_signature(path)
        from bar.policy.readers import read_onnx_props

        props = read_onnx_props(path)
    except Exception as exc:
        raise BarError(f"{path} is not a readable ONNX file: {exc}") from None
    report: dict[str, Any] = {
        "file": str(path),
        "inputs": [str(i) for i in inputs],
        "outputs": [str(o) for o in outputs],
    }
    try:
        OnnxPolicyModel(path)
        report["onnxruntime"] = "loads"
    except BarError as exc:
        report["onnxruntime"] = str(exc)
    joints = _robot_joints(config)[0] if config else None
    from bar.policy.policy_file import read_metadata

    reading = read_props(props) if joints is None else read_metadata(path, joints)
    report["metadata_source"] = reading.source or None
    report["where"] = reading.where
    report["notes"] = reading.notes
    report["problems"] = list(reading.problems)
    report["other_keys"] = sorted(k for k in props if not k.startswith("bar.policy.v"))
    meta = reading.metadata
    if meta is not None:
        n = len(meta.joint_names)
        layout: list[dict[str, Any]] = []
        for term in meta.observations:
            size = term.size or static_size(term, n)
            layout.append({"name": term.name, "size": size, "history": term.history,
                           "scale": term.scale, "clip": term.clip, "params": term.params})
        report["metadata"] = {
            "joint_names": meta.joint_names, "policy_dt": meta.policy_dt,
            "default_joint_position": meta.default_joint_position,
            "action_scale": meta.action_scale, "stiffness": meta.stiffness,
            "damping": meta.damping, "observations": layout,
            "observation_dim": (sum(t["size"] * t["history"] for t in layout)
                                if all(t["size"] for t in layout) else None),
            "description": meta.description,
        }
        obs_dim = report["metadata"]["observation_dim"]
        from bar.policy.errors import PolicyError
        from bar.policy.onnx_model import signature_problems
        from bar.policy.terms import term_class

        for term in meta.observations:
            try:
                term_class(term.name)
            except PolicyError as exc:
                report["problems"].append(str(exc))
        if obs_dim is not None:
            report["problems"] += signature_problems(inputs, outputs, obs_dim, n)
        elif len(inputs) != 1:
            report["problems"] += signature_problems(inputs, outputs, 0, n)[:1]
    elif len(inputs) != 1:
        from bar.policy.onnx_model import signature_problems

        report["problems"] += signature_problems(inputs, outputs, 0, 0)[:1]
    report["disagreements"] = _disagreements(path, config) if config else []
    return report


def _disagreements(path: Path, config: str) -> list[str]:
    from bar.config.policy_runner import runner_target
    from bar.controllers.rl_policy import RLPolicyParams, onnx_problems
    from bar.policy.checks import robot_problems, tick_problem
    from bar.policy.engine import load_metadata
    from bar.policy.runner_spec import PolicyRunnerSpec
    from bar.policy.runner_target import target_problems
    from bar.validation import load_validated

    report = load_validated(config)
    loaded = report.loaded
    try:
        reading = load_metadata(path)
    except BarError as exc:
        return [str(exc)]
    meta = reading.metadata
    assert meta is not None
    out = [f"robot: {m}" for m in robot_problems(meta, loaded.robot.joint_limits(), path.name,
                                                 reading.where)]
    rate = loaded.config.controller_manager.update_rate
    if problem := tick_problem(meta.policy_dt, rate):
        out.append(f"controller_manager: {path.name}: {problem}")
    resolved = path.resolve()
    for name, params in loaded.params.items():
        if not isinstance(params, RLPolicyParams):
            continue
        uses = params.policy_path(loaded.path.parent)
        if uses is None or uses.resolve() != resolved:
            continue
        out += [f"{name}.params.{key}: {msg}"
                for key, msg in onnx_problems(params, loaded.path.parent, rate, name)]
    spec = loaded.config.policy_runner or PolicyRunnerSpec()
    try:
        target = runner_target(loaded, spec)
    except BarError as exc:
        out.append(f"policy_runner: {exc}")
    else:
        out += [f"policy_runner ({spec.controller}): {msg}"
                for key, msg in target_problems(target, path, reading)
                if key == "controller" or "stale" in msg]
    return list(dict.fromkeys(out))


def run_inspect(args: argparse.Namespace) -> int:
    """Print what the file holds and what disagrees."""
    report = _inspect(Path(args.file), args.config)
    if args.format == "json":
        print(json.dumps(report, indent=2))
    else:
        print(_format_inspect(report, args.config))
    bad = report["problems"] or report["disagreements"] or "metadata" not in report
    return 1 if bad else 0


def _format_inspect(r: dict[str, Any], config: str | None) -> str:
    lines = [f"{r['file']}", "inputs:"]
    lines += [f"  {i}" for i in r["inputs"]]
    lines.append("outputs:")
    lines += [f"  {o}" for o in r["outputs"]]
    lines.append(f"onnxruntime: {r['onnxruntime']}")
    lines.append(f"metadata: {r['metadata_source'] or 'none found'}")
    meta = r.get("metadata")
    if meta:
        where = r["where"]
        lines.append(f"  joints ({len(meta['joint_names'])}, action order; "
                     f"{where.get('joint_names', '')}): {', '.join(meta['joint_names'])}")
        lines.append(f"  policy_dt: {meta['policy_dt']} s ({where.get('policy_dt', '')})")
        for key in ("default_joint_position", "action_scale", "stiffness", "damping"):
            values = ", ".join(f"{v:g}" for v in meta[key])
            lines.append(f"  {key} ({where.get(key, '')}): [{values}]")
        dim = meta["observation_dim"]
        lines.append(f"  observations ({dim if dim is not None else '?'} values, packing order; "
                     f"{where.get('observations', '')}):")
        for t in meta["observations"]:
            extra = []
            if t["history"] > 1:
                extra.append(f"history {t['history']}")
            if t["scale"] != 1.0:
                extra.append(f"scale {t['scale']}")
            if t["clip"] is not None:
                extra.append(f"clip {t['clip']}")
            if t["params"]:
                extra.append(", ".join(f"{k}={v}" for k, v in t["params"].items()))
            size = t["size"] if t["size"] is not None else "?"
            lines.append(f"    {t['name']:<24} {size:>4}  {'; '.join(extra)}")
        if meta["description"]:
            lines.append(f"  description: {meta['description']}")
    if r["other_keys"]:
        lines.append(f"other metadata_props keys: {', '.join(r['other_keys'])}")
    for note in r["notes"]:
        lines.append(f"note: {note}")
    for problem in r["problems"]:
        lines.append(f"problem: {problem}")
    if config:
        if r["disagreements"]:
            lines.append(f"disagreements with {config}:")
            lines += [f"  {d}" for d in r["disagreements"]]
        else:
            lines.append(f"agrees with {config}")
    return "\n".join(lines)


# ------------------------------------------------------------------------ attach
def _robot_joints(config: str | None) -> tuple[list[str] | None, Any]:
    """The robot file's joint names (its order) and limits, or (None, None)."""
    if config is None:
        return None, None
    from bar.validation import load_validated

    report = load_validated(config)
    limits = report.loaded.robot.joint_limits()
    return [lim.name for lim in limits], limits


def _metadata_from_file(path: Path, source: Path, joints: list[str] | None) -> Any:
    """PolicyMetadata from META (bar's YAML, unitree deploy.yaml, holosoma/mjlab keys)."""
    from bar.config.policy_metadata import metadata_from_file

    converted = metadata_from_file(path, source, joints)
    for note in converted.notes:
        print(f"note: {note}")
    return converted.metadata, converted.kind


def run_attach(args: argparse.Namespace) -> int:
    """Read META (any known format), check it against the model and robot, write OUT."""
    from bar.policy.checks import robot_problems
    from bar.policy.onnx_model import attach_metadata, graph_signature, signature_problems
    from bar.policy.terms import static_size

    source = Path(args.file)
    if not source.is_file():
        raise BarError(f"{source} does not exist")
    joints, limits = _robot_joints(args.config)
    meta, kind = _metadata_from_file(Path(args.metadata), source, joints)
    n = len(meta.joint_names)
    sizes = [t.size or static_size(t, n) for t in meta.observations]
    try:
        inputs, outputs = graph_signature(source)
    except Exception as exc:
        raise BarError(f"{source} is not a readable ONNX file: {exc}") from None
    known = [s for s in sizes if s is not None]
    if len(known) == len(sizes):
        obs_dim = sum(s * t.history for s, t in zip(known, meta.observations, strict=True))
        problems = signature_problems(inputs, outputs, obs_dim, n)
        if problems:
            raise BarError(f"{args.metadata} does not fit {source.name}: " + "; ".join(problems))
    if limits is not None:
        problems = robot_problems(meta, limits, Path(args.metadata).name)
        if problems:
            raise BarError(f"{args.metadata} does not fit {args.config}: " + "; ".join(problems))
    out = attach_metadata(source, meta, Path(args.output))
    print(f"wrote {out}: bar.policy.v1 from {kind} metadata, {n} joints, "
          f"{len(meta.observations)} observation terms, policy_dt {meta.policy_dt} s")
    return 0


# --------------------------------------------------------------------------- run
RUNNER_SKIPS = ("hardware", "controllers.policies")
"""Checks ``bar policy run`` leaves out: of parts of the robot file it does not run."""


def run_run(args: argparse.Namespace) -> int:
    """The runner process: until SIGINT/SIGTERM (or --duration), then a JSON summary."""
    from bar.runtime.runner import alive_name, make_runner
    from bar.transport import Bus
    from bar.transport.zenoh_bridge import ZenohBridge
    from bar.validation import load_validated

    # The runner process runs neither the hardware nor the stack's in-process policies: the
    # stack that runs them checks them (bar sim and bar run validate the whole file).
    report = load_validated(args.config, skip=RUNNER_SKIPS)
    loaded = report.loaded
    transport = loaded.config.transport
    endpoints = args.connect or transport.peer_endpoints()
    bus = Bus()
    runner = make_runner(loaded, bus, args.policy)
    bridge = ZenohBridge(bus, connect=endpoints, key_prefix=transport.key_space(),
                         subscribe=runner.topics_in(), publish=runner.topics_out(),
                         types=transport.types, limits=transport.payload_limits(),
                         auth=transport.auth)
    stop = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    bridge.open()
    try:
        bridge.declare_alive(alive_name(runner.target.controller))
        meta = runner.metadata
        print(f"policy runner: {runner.path.name} → {runner.command_topic} every "
              f"{meta.policy_dt} s (on the stack's clock); Zenoh peer of "
              f"{', '.join(endpoints)}; Ctrl-C to stop", flush=True)
        stop.wait(args.duration)
    finally:
        bridge.close()
        runner.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    summary = runner.summary()
    summary["zenoh"] = {"received": dict(bridge.received), "sent": dict(bridge.sent),
                        "decode_errors": dict(bridge.decode_errors)}
    text = json.dumps(summary)
    print(text, flush=True)
    if hasattr(runner, "scores_line"):
        print(f"piano: {runner.scores_line()}", flush=True)
    if args.summary:
        Path(args.summary).write_text(json.dumps(summary, indent=2) + "\n")
    return 0
