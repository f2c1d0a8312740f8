"""Real policy files bar did not write: holosoma_inference's G1 and T1 locomotion policies.

``make test`` downloads the pinned wheel into ``.venv/policy-wheels`` (without installing
it); when it is not there the fixture downloads it the same way, and the tests skip, saying
why, only when that fails (no network).
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
WHEELS = ROOT / ".venv" / "policy-wheels"
HOLOSOMA = "holosoma-inference==0.1.3"
WHEEL_NAME = "holosoma_inference-0.1.3-py3-none-any.whl"
LOCO = "holosoma_inference/models/loco"
G1_PPO = f"{LOCO}/g1_29dof/ppo_g1_29dof.onnx"
G1_FASTSAC = f"{LOCO}/g1_29dof/fastsac_g1_29dof.onnx"
T1_PPO = f"{LOCO}/t1_29dof/ppo_t1_29dof.onnx"
T1_FASTSAC = f"{LOCO}/t1_29dof/fastsac_t1_29dof.onnx"
G1_DANCE = "holosoma_inference/models/wbt/ppo_g1_29dof_dancing.onnx"


def holosoma_wheel() -> Path:
    """The cached wheel, downloaded on first use; skips when it cannot be had."""
    wheel = WHEELS / WHEEL_NAME
    if not wheel.is_file():
        WHEELS.mkdir(parents=True, exist_ok=True)
        done = subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps",
                               HOLOSOMA, "-d", str(WHEELS)], capture_output=True, text=True,
                              timeout=300)
        if done.returncode != 0 or not wheel.is_file():
            pytest.skip(f"cannot download {HOLOSOMA} into {WHEELS}: {done.stderr.strip()[-300:]}")
    return wheel


@pytest.fixture(scope="session")
def holosoma_models(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Directory holding the wheel's ONNX files at their wheel paths."""
    out = tmp_path_factory.mktemp("holosoma")
    with zipfile.ZipFile(holosoma_wheel()) as wheel:
        wheel.extractall(out, [n for n in wheel.namelist() if n.endswith(".onnx")])
    return out
