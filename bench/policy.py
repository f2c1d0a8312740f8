"""Policy benchmarks: one in-process step against a bare session, and the remote loop's latency.

1. **In-process step** — what RLPolicyController does at each inference: pack the
   observation from a Frame (base angular velocity, projected gravity, velocity command,
   joint positions, joint velocities, last action, phase clock — a typical locomotion
   layout for bar_lite's 23 joints, 80 values), run the session, check the action is
   finite and map it to position targets in the controller's joint order. **Baseline**:
   ``InferenceSession.run`` on the same model and an input of the same size, nothing else.
   Both take turns, repeat by repeat, in the same run; medians are reported.
   Three MLP sizes (hidden layers 64-64, 256-128, 512-256-128 with tanh); weights are
   random with a fixed seed — the numbers do not depend on them.

2. **Remote loop latency** — a stack-side bridge and a runner-side bridge in two processes
   on loopback: the time from publishing a JointState on the stack's bus to receiving the
   MITCommand that answers it (Zenoh both ways, decode, pack, infer, encode), measured in the
   stack's process with ``time.perf_counter``. The runner process is ``bar policy run`` on
   bar_lite with the demo policy; states are stamped on the 20 ms policy grid so every one
   is answered, sent one at a time.

    .venv/bin/python bench/policy.py [--repeats 9] [--iterations 2000] [--samples 1000]
"""

from __future__ import annotations

import argparse
import gc
import itertools
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from bar.msgs import Header, JointState, MITCommand
from bar.policy.build import mlp_policy
from bar.policy.engine import PolicyEngine
from bar.policy.metadata import METADATA_KEY, PolicyMetadata
from bar.policy.onnx_model import OnnxPolicyModel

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


def time_loop(fn, iterations: int) -> float:  # type: ignore[no-untyped-def]
    start = time.perf_counter_ns()
    for _ in range(iterations):
        fn()
    return (time.perf_counter_ns() - start) / iterations / 1000.0


def _bench_one(path: Path, meta: PolicyMetadata, repeats: int,
               iterations: int) -> tuple[float, float]:
    target = list(reversed(meta.joint_names))  # a real permutation to map
    engine = PolicyEngine(meta, OnnxPolicyModel(path), target)
    q = np.random.default_rng(1).normal(0, 0.1, N)
    engine.frame.angular_velocity[:] = [0.1, -0.2, 0.05]
    t = [0.0]

    def step() -> None:
        engine.set_state(q, q)
        t[0] += 0.02
        engine.step(t[0])

    bare = OnnxPolicyModel(path).session
    x = np.zeros((1, OBS), dtype=np.float32)
    feed = {bare.get_inputs()[0].name: x}

    def baseline() -> None:
        bare.run(None, feed)

    for _ in range(200):
        step()
        baseline()
    ours, theirs = [], []
    gc.disable()
    try:
        for _ in range(repeats):
            ours.append(time_loop(step, iterations))
            theirs.append(time_loop(baseline, iterations))
    finally:
        gc.enable()
    return statistics.median(ours), statistics.median(theirs)


def bench_step(repeats: int, iterations: int) -> list[tuple[str, float, float]]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for hidden in ([64, 64], [256, 128], [512, 256, 128]):
            path = Path(tmp) / "p.onnx"
            meta = build_model(path, hidden)
            ours, theirs = _bench_one(path, meta, repeats, iterations)
            rows.append(("-".join(map(str, hidden)), ours, theirs))
    return rows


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
        bus = Bus()
        bridge = ZenohBridge(bus, listen=[endpoint], publish=["/lite/joint_states"],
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
            from bar.config import load_config

            names = load_config(config).robot.joint_names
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
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--iterations", type=int, default=2000)
    parser.add_argument("--samples", type=int, default=1000)
    args = parser.parse_args()
    print(f"in-process policy step (pack {OBS} values, infer, map 23 joints) vs bare "
          "InferenceSession.run")
    print(f"  {'hidden':<14} {'bar µs':>8} {'bare µs':>8} {'ratio':>7}")
    worst = 0.0
    for hidden, ours, theirs in bench_step(args.repeats, args.iterations):
        worst = max(worst, ours / theirs)
        print(f"  {hidden:<14} {ours:8.1f} {theirs:8.1f} {ours / theirs:6.2f}×")
    print(f"  aim ≤ 1.5×: {'met' if worst <= 1.5 else 'not met'} for every size"
          if worst <= 1.5 else "  aim ≤ 1.5×: not met for every size (see docs/policies.md)")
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
