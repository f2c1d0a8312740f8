"""Runner types by name: bar's two, did-you-mean, and a runner type from another package.

The plugin tests install a real (if tiny) distribution, as the controller plugin tests do:
a ``*.dist-info`` directory with METADATA and entry_points.txt next to a module, on a tmp
path put on ``sys.path`` — what ``importlib.metadata`` finds for a pip-installed package.
Nothing in bar is edited for the plugin to work.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from bar.config.policy_runner import runner_target
from bar.msgs import Header, JointState, MITCommand
from bar.policy.errors import PolicyError
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.policy.runner_types import RUNNER_ENTRY_POINT_GROUP, UnknownRunnerType
from bar.policy.runners import RunnerRegistry, default_runner_registry
from bar.runtime.runner import PolicyRunner, make_runner, runner_class
from bar.runtime.runner.piano import PianoPolicyRunner
from bar.transport import Bus
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[4]

ECHO_MODULE = '''
from bar.runtime.runner import PolicyRunner


class EchoRunner(PolicyRunner):
    """Counts its steps in the summary."""

    @classmethod
    def spec_problems(cls, spec):
        if spec.inputs.velocity_command[0] > 1.0:
            return [("inputs", "EchoRunner walks slowly: velocity_command[0] <= 1")]
        return []

    def after_step(self, stamp, episode_time):
        self.echoed = getattr(self, "echoed", 0) + 1

    def summary(self):
        return {**super().summary(), "echoed": getattr(self, "echoed", 0)}


class NotARunner:
    pass
'''


def install_plugin(root: Path, monkeypatch: pytest.MonkeyPatch,
                   entry_points: dict[str, str]) -> str:
    """Install ``acme-runners`` on ``root``; ``entry_points`` maps names to attributes of its
    module (or to a whole ``module:attr``). Returns the module's name."""
    module = f"acme_echo_{uuid.uuid4().hex[:8]}"  # fresh per test: nothing cached
    (root / f"{module}.py").write_text(ECHO_MODULE)
    dist = root / "acme_runners-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-runners\nVersion: 0.1.0\n")
    lines = [f"[{RUNNER_ENTRY_POINT_GROUP}]"]
    for name, target in entry_points.items():
        lines.append(f"{name} = {target if ':' in target else f'{module}:{target}'}")
    (dist / "entry_points.txt").write_text("\n".join(lines) + "\n")
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.delitem(sys.modules, module, raising=False)
    return module


def robot_with_runner(tmp_path: Path, runner_type: str) -> Path:
    """A copy of configs/ (and the statechart) whose bar_lite.yaml names ``runner_type``."""
    configs = tmp_path / "configs"
    shutil.copytree(ROOT / "configs", configs)
    shutil.copytree(ROOT / "statecharts", tmp_path / "statecharts")
    robot = configs / "bar_lite.yaml"
    text = robot.read_text()
    assert "\npolicy_runner:\n" in text
    robot.write_text(text.replace("\npolicy_runner:\n",
                                  f"\npolicy_runner:\n  type: {runner_type}\n"))
    return robot


def joint_state(names: list[str], stamp: float) -> JointState:
    n = len(names)
    return JointState(Header(stamp), names, np.zeros(n), np.zeros(n), np.zeros(n))


# ---------------------------------------------------------------------------- built-ins


def test_the_builtin_types_resolve_to_the_runtime_runners() -> None:
    registry = default_runner_registry()
    assert registry.resolve("bar/PolicyRunner") is PolicyRunner
    assert registry.resolve("bar/PianoPolicyRunner") is PianoPolicyRunner
    assert {"bar/PolicyRunner", "bar/PianoPolicyRunner"} <= set(registry.names())
    assert registry.names() == sorted(registry.names())


def test_an_unknown_type_names_the_closest_known_one() -> None:
    with pytest.raises(UnknownRunnerType) as info:
        runner_class("bar/PianoPolicyRuner")
    assert info.value.suggestion == "bar/PianoPolicyRunner"
    assert "did you mean 'bar/PianoPolicyRunner'?" in str(info.value)
    assert "bar/PolicyRunner" in str(info.value)


def test_the_spec_refuses_an_unknown_type_with_a_suggestion() -> None:
    with pytest.raises(ValidationError, match="did you mean 'bar/PolicyRunner'"):
        PolicyRunnerSpec(type="bar/PolicyRuner")
    assert PolicyRunnerSpec().type == "bar/PolicyRunner"


def test_a_misspelt_type_is_a_located_problem_of_the_robot_file(tmp_path: Path) -> None:
    robot = robot_with_runner(tmp_path, "bar/PianoPolicyRuner")
    report = validate_path(robot)
    assert report.loaded is None
    [problem] = [p for p in report.problems if "runner type" in p.message]
    assert "did you mean 'bar/PianoPolicyRunner'?" in problem.message
    assert problem.location is not None and problem.location.file == str(robot)
    line = robot.read_text().splitlines()[problem.location.line - 1]
    assert line.strip() == "type: bar/PianoPolicyRuner"


def test_bar_validate_reports_what_a_runner_type_needs(tmp_path: Path) -> None:
    report = validate_path(robot_with_runner(tmp_path, "bar/PianoPolicyRunner"))
    assert [p.message for p in report.problems] == [
        "bar/PianoPolicyRunner needs inputs.song.midi"]


# ------------------------------------------------------------------------------ plugins


def test_a_runner_type_from_another_package_runs_with_no_edit_in_bar(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "site").mkdir()
    module = install_plugin(tmp_path / "site", monkeypatch, {"acme/EchoRunner": "EchoRunner"})
    report = validate_path(robot_with_runner(tmp_path, "acme/EchoRunner"))
    assert report.problems == []
    assert report.loaded is not None
    bus = Bus()
    out: list[MITCommand] = []
    bus.subscribe("/remote_policy_controller/command", out.append)
    runner = make_runner(report.loaded, bus)
    assert type(runner).__module__ == module and type(runner).__name__ == "EchoRunner"
    names = report.loaded.robot.joint_names
    pub = bus.publisher("/lite/joint_states")
    for k in range(25):
        pub.publish(joint_state(names, 0.002 * k))
    assert [round(c.header.stamp, 6) for c in out] == [0.0, 0.02, 0.04]
    assert runner.summary()["echoed"] == 3


def test_a_plugin_types_own_spec_check_is_reported_by_validate(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "site").mkdir()
    install_plugin(tmp_path / "site", monkeypatch, {"acme/EchoRunner": "EchoRunner"})
    robot = robot_with_runner(tmp_path, "acme/EchoRunner")
    robot.write_text(robot.read_text().replace(
        "  type: acme/EchoRunner\n",
        "  type: acme/EchoRunner\n  inputs: {velocity_command: [2.0, 0.0, 0.0]}\n"))
    problems = validate_path(robot).problems
    assert [p.message for p in problems] == ["EchoRunner walks slowly: velocity_command[0] <= 1"]


def test_a_plugin_type_is_suggested_for_a_misspelt_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    install_plugin(tmp_path, monkeypatch, {"acme/EchoRunner": "EchoRunner"})
    with pytest.raises(ValidationError, match="did you mean 'acme/EchoRunner'"):
        PolicyRunnerSpec(type="acme/EchoRuner")


def test_a_broken_plugin_is_an_error_naming_it_and_hides_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    install_plugin(tmp_path, monkeypatch, {
        "acme/EchoRunner": "EchoRunner",
        "acme/Broken": "no_such_module_anywhere_xyz:Thing",
        "acme/Nope": "NotARunner",
    })
    registry = RunnerRegistry()
    with pytest.raises(PolicyError, match=r"'acme/Broken' \(no_such_module_anywhere_xyz:Thing\) "
                                          "failed to load: ModuleNotFoundError"):
        registry.resolve("acme/Broken")
    with pytest.raises(PolicyError, match=r"'acme/Nope' .* is not a runner"):
        registry.resolve("acme/Nope")
    assert registry.resolve("acme/EchoRunner").__name__ == "EchoRunner"
    assert registry.resolve("bar/PolicyRunner") is PolicyRunner


def test_a_plugin_cannot_replace_a_builtin_type(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    install_plugin(tmp_path, monkeypatch, {"bar/PolicyRunner": "EchoRunner"})
    assert runner_class("bar/PolicyRunner") is PolicyRunner


def test_bar_validate_in_a_fresh_process_finds_the_plugin(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    site = tmp_path / "site"
    site.mkdir()
    install_plugin(site, monkeypatch, {"acme/EchoRunner": "EchoRunner"})
    robot = robot_with_runner(tmp_path, "acme/EchoRunner")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]))
    done = subprocess.run([sys.executable, "-m", "bar.cli.main", "validate", str(robot)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    typo = robot_with_runner(tmp_path / "typo", "acme/EchoRuner")
    done = subprocess.run([sys.executable, "-m", "bar.cli.main", "validate", str(typo)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert done.returncode == 1
    assert "did you mean 'acme/EchoRunner'?" in done.stderr + done.stdout
    assert "Traceback" not in done.stderr


def test_the_runner_target_holds_what_the_runner_needs() -> None:
    report = validate_path(ROOT / "configs" / "bar_lite.yaml")
    assert report.loaded is not None
    loaded = report.loaded
    spec = loaded.config.policy_runner
    assert spec is not None
    target = runner_target(loaded, spec)
    params = loaded.params["remote_policy_controller"]
    assert target.controller == "remote_policy_controller"
    assert list(target.joints) == params.joints  # type: ignore[attr-defined]
    assert target.stale_command_timeout_ms == 100
    assert target.update_rate == loaded.config.controller_manager.update_rate
    assert [lim.name for lim in target.limits] == loaded.robot.joint_names
    assert target.base_dir == loaded.path.parent
    assert target.command_topic == "/remote_policy_controller/command"
    assert target.topics_in() == ["/lite/joint_states", "/imu/data", "/control_mode",
                                   "/velocity_command"]
    with pytest.raises(AttributeError):
        target.controller = "other"  # type: ignore[misc]


def test_a_target_for_a_controller_that_is_not_remote_is_refused() -> None:
    report = validate_path(ROOT / "configs" / "bar_lite.yaml")
    assert report.loaded is not None
    with pytest.raises(PolicyError, match=r"'standby_controller' is not a "
                                          r"bar/RemotePolicyController of bar_lite\.yaml"):
        runner_target(report.loaded, PolicyRunnerSpec(controller="standby_controller"))
