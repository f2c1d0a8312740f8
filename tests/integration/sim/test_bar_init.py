"""`bar init --from-mjcf` on models bar did not write: the result validates and simulates.

The models come from packages on PyPI: gymnasium (a test dependency) and dm_control, whose
wheel ``make test`` downloads into ``.venv/mjcf-wheels`` without installing it (we only
need its MJCF files: the 56-joint CMU humanoid).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import gymnasium
import pytest
from in_process import bar_main as run_bar  # the console script's main, in this process
from sim_helpers import ROOT

GYM_ASSETS = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets"
WHEELS = ROOT / ".venv" / "mjcf-wheels"


@pytest.fixture(scope="module")
def cmu_humanoid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    wheels = sorted(WHEELS.glob("dm_control-*.whl"))
    if not wheels:
        pytest.skip(f"no dm_control wheel in {WHEELS} (make test downloads it)")
    out = tmp_path_factory.mktemp("dm_control")
    with zipfile.ZipFile(wheels[-1]) as wheel:
        wanted = [n for n in wheel.namelist()
                  if n.startswith("dm_control/suite/") and n.endswith(".xml")]
        wheel.extractall(out, wanted)
    return out / "dm_control/suite/humanoid_CMU.xml"


def _init_and_sim(model: Path, tmp_path: Path, *extra: str) -> dict:  # type: ignore[type-arg]
    robot = tmp_path / f"{model.stem}.yaml"
    made = run_bar("init", "--from-mjcf", str(model), "-o", str(robot), *extra)
    assert made.returncode == 0, made.stdout + made.stderr
    assert (tmp_path / f"{model.stem}_statechart.yaml").exists()
    checked = run_bar("validate", str(robot))
    assert checked.returncode == 0, checked.stdout
    summary = tmp_path / "summary.json"
    ran = run_bar("sim", str(robot), "--quiet", "--duration", "7", "--summary", str(summary))
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert "Traceback" not in ran.stdout + ran.stderr
    return json.loads(summary.read_text())  # type: ignore[no-any-return]


def test_a_fixed_base_arm_reaches_its_reference_pose(tmp_path: Path) -> None:
    summary = _init_and_sim(GYM_ASSETS / "reacher.xml", tmp_path)
    assert [t["to"] for t in summary["transitions"]][:3] == ["damping", "standby", "locomotion"]
    assert summary["standby_pose_error_rad"] < 0.05


def test_a_free_floating_humanoid_is_held_by_its_support(tmp_path: Path) -> None:
    summary = _init_and_sim(GYM_ASSETS / "humanoid.xml", tmp_path)
    robot = (tmp_path / "humanoid.yaml").read_text()
    assert "base: floating" in robot and robot.count("position_limits") == 17
    assert "support: {type: weld" in robot
    assert summary["base"]["fell"] is False, "bar init holds a floating base"
    assert [t["to"] for t in summary["transitions"]][:3] == ["damping", "standby", "locomotion"]
    assert summary["safety_events"] == []


def test_a_model_with_56_joints_from_dm_control(cmu_humanoid: Path, tmp_path: Path) -> None:
    summary = _init_and_sim(cmu_humanoid, tmp_path)
    robot = (tmp_path / "humanoid_CMU.yaml").read_text()
    assert robot.count("position_limits") == 56
    assert summary["sim_time_s"] > 6.9


def test_an_existing_file_is_not_overwritten(tmp_path: Path) -> None:
    robot = tmp_path / "reacher.yaml"
    robot.write_text("mine\n")
    result = run_bar("init", "--from-mjcf", str(GYM_ASSETS / "reacher.xml"), "-o", str(robot))
    assert result.returncode == 1 and "--force" in result.stderr
    assert robot.read_text() == "mine\n"


def test_a_model_that_is_not_mjcf_is_a_clear_error(tmp_path: Path) -> None:
    bogus = tmp_path / "model.xml"
    bogus.write_text("not xml at all")
    result = run_bar("init", "--from-mjcf", str(bogus), "-o", str(tmp_path / "r.yaml"))
    assert result.returncode == 1
    assert "cannot be read" in result.stderr and "Traceback" not in result.stderr
