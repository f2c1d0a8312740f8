"""Policy benchmarks: one in-process step against a bare session, and the remote loop's latency.

1. **In-process step** — what RLPolicyController does at each inference: pack the
   observation from a Frame (base angular velocity, projected gravity, velocity command,
   joint positions, joint velocities, last action, phase clock — a typical locomotion
   layout for bar_lite's 23 joints, 80 values), run the session, check the action is
   finite and map it to position targets in the controller's joint order. **Baseline**:
   ``InferenceSession.run`` on the same model, in a session of its own made with the same
   ``SessionOptions`` (one intra-op thread, printed for both), fed the observation bar
   packs, nothing else. The two take turns block by block (``--iterations`` calls a block,
   ``--repeats`` blocks each, the order reversed every other block) in the same run; each
   block is timed in process CPU time (``--clock wall`` for the wall clock), and the
   median and p90 of the blocks are printed with their ratios. A bare
   ``run_with_iobinding`` (ORT's own floor) is measured alike, for reference only.
   Three MLP sizes (hidden layers 64-64, 256-128, 512-256-128 with tanh); weights are
   random with a fixed seed — the numbers do not depend on them.

2. **Remote loop latency** — a stack-side bridge and a runner-side bridge in two processes
   on loopback: the time from publishing a JointState on the stack's bus to receiving the
   MITCommand that answers it (Zenoh both ways, decode, pack, infer, encode), measured in the
   stack's process with ``time.perf_counter``. The runner process is ``bar policy run`` on
   bar_lite with the demo policy; states are stamped on the 20 ms policy grid so every one
   is answered, sent one at a time.

    .venv/bin/python bench/policy.py [--repeats 200] [--iterations 100] [--clock cpu]
                                     [--samples 1000] [--no-remote]
"""

from __future__ import annotations

import argparse
import gc
import itertools
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bar.msgs import Header, JointState, MITCommand
from bar.policy.build import mlp_policy
from bar.policy.engine import PolicyEngine
from bar.policy.metadata import METADATA_KEY, PolicyMetadata
from bar.policy.onnx_model import OnnxPolicyModel, session_options

ROOT = Path(__file__).resolve().parents[1]

N = 23
TERMS = [
    {"name": "base_angular_velocity", "scale": 0.25},
    {"name": "projected_gravity"},
    {"name": "velocity_command"},
    {"name": "joint_position"},
    {"name": "joint_velocity", "scale": 0.05},
    {"name": "last_action"},
    {"name": "phase_clock", "params": {"period_s": 0.8}},
]
OBS = 3 + 3 + 3 + 3 * N + 2


def build_model(path: Path, hidden: list[int]) -> PolicyMetadata:
    joints = [f"joint_{i}" for i in range(N)]
    meta = PolicyMetadata(joint_names=joints, default_joint_position=[0.0] * N,
                          action_scale=[0.25] * N, stiffness=[50.0] * N, damping=[2.0] * N,
                          policy_dt=0.02, observations=TERMS)
    rng = np.random.default_rng(0)
    sizes = [OBS, *hidden, N]
    layers = [(rng.normal(0, 1 / np.sqrt(a), (a, b)), np.zeros(b))
              for a, b in itertools.pairwise(sizes)]
    path.write_bytes(mlp_policy(layers, metadata={METADATA_KEY: meta.to_json()})
                     .SerializeToString())  # type: ignore[attr-defined]
    return meta


@dataclass
class StepRow:
    """One MLP size: the per-block means (µs) of each side."""

    hidden: str
    ours: list[float]
    bare: list[float]
    floor: list[float]
    threads: tuple[int, int]


CLOCK = time.process_time_ns


def _block(fn: Callable[[], object], iterations: int) -> float:
    """Mean CPU µs of one call of ``fn`` over ``iterations`` calls in a row.

    The process's CPU time, not the wall clock: on a machine shared with other work a block
    the scheduler preempts would count the other work's time (a block of 100 steps is
    ~1 ms, a time slice several). Both sides are measured alike; the sessions run in the
    calling thread (one intra-op thread), so nothing of theirs escapes the count.
    """
    clock = CLOCK
    start = clock()
    for _ in range(iterations):
        fn()
    return (clock() - start) / iterations / 1000.0


def _bench_one(name: str, path: Path, meta: PolicyMetadata, repeats: int,
               iterations: int) -> StepRow:
    import onnxruntime as ort

    target = list(reversed(meta.joint_names))  # a real permutation to map
    engine = PolicyEngine(meta, OnnxPolicyModel(path), target)
    q = np.random.default_rng(1).normal(0, 0.1, N)
    engine.frame.angular_velocity[:] = [0.1, -0.2, 0.05]
    set_state, step = engine.set_state, engine.step
    t = [0.0]

    def ours() -> None:
        set_state(q, q)
        t[0] += 0.02
        step(t[0])

    # The baseline: a session of its own with the very options bar's sessions get, fed the
    # observation bar packs (copied once), through the public InferenceSession.run.
    bare = ort.InferenceSession(str(path), session_options(), providers=["CPUExecutionProvider"])
    ours()
    x = engine.packer.output.copy()
    feed = {bare.get_inputs()[0].name: x}
    run = bare.run

    def baseline() -> None:
        run(None, feed)

    # For reference only (not the aim's baseline): ORT's own floor, a bare IOBinding run.
    binding = bare.io_binding()
    y = np.zeros((1, N), dtype=np.float32)
    binding.bind_input(bare.get_inputs()[0].name, "cpu", 0, np.float32, list(x.shape),
                       x.ctypes.data)
    binding.bind_output(bare.get_outputs()[0].name, "cpu", 0, np.float32, list(y.shape),
                        y.ctypes.data)

    def floor() -> None:
        bare.run_with_iobinding(binding)

    threads = tuple(int(s.get_session_options().intra_op_num_threads)
                    for s in (engine.model.session, bare))
    for _ in range(500):
        ours()
        baseline()
        floor()
    row = StepRow(name, [], [], [], threads)
    sides = [(ours, row.ours), (baseline, row.bare), (floor, row.floor)]
    gc.disable()
    try:
        for k in range(repeats):
            # Interleaved block by block, the order reversed every other block, so drift
            # in the machine's load falls on every side alike.
            for fn, into in (sides if k % 2 == 0 else sides[::-1]):
                into.append(_block(fn, iterations))
    finally:
        gc.enable()
    return row


def bench_step(repeats: int, iterations: int) -> list[StepRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for hidden in ([64, 64], [256, 128], [512, 256, 128]):
            path = Path(tmp) / "p.onnx"
            meta = build_model(path, hidden)
            rows.append(_bench_one("-".join(map(str, hidden)), path, meta, repeats, iterations))
    return rows


def p90(values: list[float]) -> float:
    return float(np.percentile(values, 90))


def bench_remote(samples: int) -> tuple[float, float, float] | str:
    import socket

    from bar.transport import Bus
    from bar.transport.zenoh_bridge import ZenohBridge

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    endpoint = f"tcp/127.0.0.1:{port}"
    with tempfile.TemporaryDirectory() as tmp:
        text = (ROOT / "configs" / "bar_lite.yaml").read_text()
        text = text.replace("model: models/", f"model: {ROOT}/configs/models/")
        text = text.replace("policy: policies/", f"policy: {ROOT}/configs/policies/")
        text = text.replace("tcp/127.0.0.1:7448", endpoint)
        text = text.replace("hardware:", f"mode_manager:\n  statechart: {ROOT}/statecharts/"
                            "mode_manager.yaml\n\nhardware:", 1)
        config = Path(tmp) / "robot.yaml"
        config.write_text(text)
        from bar.config import load_config

        loaded = load_config(config)
        bus = Bus()
        # The stack's side in the robot's own key space (bar/<robot>), as bar sim's bridge.
        bridge = ZenohBridge(bus, listen=[endpoint], key_prefix=loaded.config.transport.key_space(),
                             publish=["/lite/joint_states"],
                             subscribe=["/remote_policy_controller/command"]).open()
        bridge.watch_alive("policy_runner/remote_policy_controller")
        runner = subprocess.Popen([sys.executable, "-m", "bar.cli.main", "policy", "run",
                                   str(config)], cwd=ROOT, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        try:
            if not bridge.wait_alive("policy_runner/remote_policy_controller", 30.0):
                return "the runner did not come up"
            got = threading.Event()
            arrived = [0.0]

            def on_command(msg: MITCommand) -> None:
                arrived[0] = time.perf_counter()
                got.set()

            bus.subscribe("/remote_policy_controller/command", on_command)
            names = loaded.robot.joint_names
            pub = bus.publisher("/lite/joint_states")
            latencies = []
            for k in range(samples + 50):
                got.clear()
                msg = JointState(Header(0.02 * k), list(names), np.zeros(N), np.zeros(N),
                                 np.zeros(N))
                sent = time.perf_counter()
                pub.publish(msg)
                if not got.wait(2.0):
                    return f"no answer to state {k}"
                if k >= 50:
                    latencies.append(arrived[0] - sent)
            lat = np.array(latencies) * 1e6
            return float(np.percentile(lat, 50)), float(np.percentile(lat, 99)), float(lat.max())
        finally:
            runner.terminate()
            runner.wait(10)
            bridge.close()


def main() -> int:
    parser = argparse.ArgumentParser(description="policy step and remote loop benchmarks")
    parser.add_argument("--repeats", type=int, default=200,
                        help="interleaved blocks per side and size")
    parser.add_argument("--iterations", type=int, default=100, help="calls per block")
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                        help="time blocks in process CPU time (default) or on the wall clock")
    parser.add_argument("--no-remote", action="store_true", help="the in-process step only")
    args = parser.parse_args()
    global CLOCK
    CLOCK = time.process_time_ns if args.clock == "cpu" else time.perf_counter_ns
    load = os.getloadavg()
    print(f"in-process policy step (pack {OBS} values, infer, map 23 joints) vs bare "
          f"InferenceSession.run; {args.repeats} interleaved blocks of {args.iterations} "
          f"calls per side, {args.clock} time; load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"  {'hidden':<12} {'threads':>7} {'bar µs':>13} {'bare run µs':>13} "
          f"{'ratio':>13} {'aim 1.5×':>8} {'moon 1.2×':>9} {'(ORT floor µs)':>14}")
    print(f"  {'':<12} {'':>7} {'med / p90':>13} {'med / p90':>13} {'med / p90':>13}")
    every = True
    for row in bench_step(args.repeats, args.iterations):
        ratio = statistics.median(row.ours) / statistics.median(row.bare)
        tail = p90(row.ours) / p90(row.bare)
        every &= ratio <= 1.5
        print(f"  {row.hidden:<12} {f'{row.threads[0]}/{row.threads[1]}':>7} "
              f"{statistics.median(row.ours):6.1f} {p90(row.ours):6.1f} "
              f"{statistics.median(row.bare):6.1f} {p90(row.bare):6.1f} "
              f"{ratio:5.2f}× {tail:5.2f}× "
              f"{'met' if ratio <= 1.5 else 'NOT met':>8} {'met' if ratio <= 1.2 else 'no':>9} "
              f"{statistics.median(row.floor):14.1f}")
    print("  threads: intra-op threads of bar's session / the bare one; ratio: of the medians "
          "(the aim) and of the p90s; ORT floor: a bare run_with_iobinding, for reference")
    print(f"  aim ≤ 1.5× at every size: {'met' if every else 'NOT met'}")
    if args.no_remote:
        return 0
    result = bench_remote(args.samples)
    print(f"remote loop, JointState published → MITCommand received ({args.samples} samples, "
          "two processes, Zenoh on loopback):")
    if isinstance(result, str):
        print(f"  failed: {result}")
        return 1
    p50, p99, worst_us = result
    print(f"  p50 {p50:.0f} µs, p99 {p99:.0f} µs, max {worst_us:.0f} µs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
