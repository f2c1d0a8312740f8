"""`bar policy inspect` and `bar policy attach` as a user runs them; the demo policy."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import onnx
from in_process import bar_main
from policy_helpers import BAR, ROOT, WAIT_S

DEMO = ROOT / "configs" / "policies" / "demo_arm_swing.onnx"
CONFIG = ROOT / "configs" / "bar_lite.yaml"


def entry(model: onnx.ModelProto, key: str, value: str) -> None:
    e = model.metadata_props.add()
    e.key, e.value = key, value


def bar(*args: str) -> subprocess.CompletedProcess[str]:
    """``bar ARGS``: the console script's ``main``, in this process (no interpreter start-up
    and no onnx import per command)."""
    return bar_main(*args, cwd=ROOT)


def test_inspect_the_demo_policy_against_bar_lite() -> None:
    done = bar("policy", "inspect", str(DEMO), "--config", str(CONFIG))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "obs: float32[batch, 48]" in done.stdout
    assert "actions: float32[batch, 23]" in done.stdout
    assert "metadata: bar.policy.v1" in done.stdout
    assert "NOT a learned policy" in done.stdout
    assert f"agrees with {CONFIG}" in done.stdout


def test_inspect_names_every_disagreement_with_the_robot(tmp_path: Path) -> None:
    model = onnx.load(str(DEMO))
    props = {p.key: p.value for p in model.metadata_props}
    meta = json.loads(props["bar.policy.v1"])
    meta["joint_names"][0] = "left_hip_pich"
    meta["stiffness"][22] = 16.0
    meta["policy_dt"] = 0.0125
    del model.metadata_props[:]
    entry(model, "bar.policy.v1", json.dumps(meta))
    bad = tmp_path / "bad.onnx"
    onnx.save(model, str(bad))
    done = bar("policy", "inspect", str(bad), "--config", str(CONFIG), "--format", "json")
    assert done.returncode == 1
    report = json.loads(done.stdout)
    text = "\n".join(report["disagreements"])
    assert "'left_hip_pich', which is not a joint of the robot; did you mean 'left_hip_pitch'" \
        in text
    assert "6.25 control ticks at 500 Hz" in text
    assert "remote_policy_controller" in text  # the runner's controller claims other joints


def test_attach_writes_metadata_into_a_policy_exported_elsewhere(tmp_path: Path) -> None:
    plain = onnx.load(str(DEMO))
    del plain.metadata_props[:]
    entry(plain, "exporter", "elsewhere")
    source = tmp_path / "plain.onnx"
    onnx.save(plain, str(source))
    assert bar("policy", "inspect", str(source)).returncode == 1  # nothing to read yet
    meta_yaml = tmp_path / "meta.yaml"
    meta = json.loads({p.key: p.value for p in onnx.load(str(DEMO)).metadata_props}
                      ["bar.policy.v1"])
    meta_yaml.write_text(json.dumps(meta))  # JSON is YAML
    out = tmp_path / "with_meta.onnx"
    done = bar("policy", "attach", str(source), "--metadata", str(meta_yaml), "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert bar("policy", "inspect", str(out), "--config", str(CONFIG)).returncode == 0


def test_attach_refuses_metadata_that_does_not_fit_with_file_line_column(tmp_path: Path) -> None:
    meta_yaml = tmp_path / "meta.yaml"
    meta_yaml.write_text(
        "joint_names: [a, b]\n"
        "default_joint_position: [0, 0]\n"
        "action_scale: [0.25, 0.25]\n"
        "stiffness: [10, 10]\n"
        "damping: [1, 1, 1]\n"
        "policy_dt: 0.02\n"
        "observations: [{name: joint_position}]\n")
    done = bar("policy", "attach", str(DEMO), "--metadata", str(meta_yaml), "-o",
               str(tmp_path / "x.onnx"))
    assert done.returncode == 1
    assert f"{meta_yaml}:1:1" in done.stderr and "damping has 3 values; joint_names has 2" \
        in done.stderr
    meta_yaml.write_text(meta_yaml.read_text().replace("[1, 1, 1]", "[1, 1]"))
    done = bar("policy", "attach", str(DEMO), "--metadata", str(meta_yaml), "-o",
               str(tmp_path / "x.onnx"))
    assert done.returncode == 1
    assert "input obs takes 48 values; the observation terms pack 2" in done.stderr
    assert "Traceback" not in done.stderr


def test_the_shipped_demo_policy_is_what_the_script_builds() -> None:
    done = subprocess.run([str(Path(BAR[0])), "scripts/build_demo_policy.py", "--check"],
                          cwd=ROOT, capture_output=True, text=True, timeout=WAIT_S)
    assert done.returncode == 0, done.stdout + done.stderr


def test_demo_policy_moves_the_arms_the_same_in_both_tiers() -> None:
    """START_LOCOMOTION (in-process) and START_REMOTE (runner on the bus) give the same motion."""
    from bar.runtime import ControlLoop, build_stack
    from bar.runtime.remote_runner import start_remote_runner
    from bar.validation import validate_path

    def session(intent: str) -> np.ndarray:
        report = validate_path(CONFIG)
        assert report.loaded is not None
        loop = ControlLoop(build_stack(report.loaded, chart=report.chart))
        runner = start_remote_runner(loop, CONFIG, "inprocess") if intent == "start_remote" \
            else None
        loop.start()
        mm = loop.stack.mode_manager
        for name in ("damp", "load"):
            assert mm.trigger(name).success
        loop.run_for(4.1)
        assert mm.trigger(intent).success
        i = loop.stack.manager.table.joint_names.index("left_shoulder_pitch")
        q = []
        for _ in range(1000):
            loop.tick()
            q.append(loop.stack.hardware.state.position[i])
        if runner is not None:
            runner.close()
        loop.stop()
        return np.array(q)

    full_local, full_remote = session("start_locomotion"), session("start_remote")
    # The runner hears of the activation through /control_mode (50 Hz): its first few
    # commands may still come from its previous episode. Compare once that has settled.
    local, remote = full_local[250:], full_remote[250:]
    assert local.max() - local.min() > 0.5  # a visible swing of the shoulder (rad)
    # The runner's episode starts on its own policy_dt grid, up to one policy step (10 ticks)
    # and the /control_mode report after the in-process tier's: the same motion, shifted.
    gaps = [np.abs(remote[max(lag, 0):len(remote) + min(lag, 0)]
                   - local[max(-lag, 0):len(local) - max(lag, 0)]).max()
            for lag in range(-25, 26)]
    assert min(gaps) < 0.02, gaps
    assert np.array_equal(full_remote, session("start_remote"))  # and deterministic
