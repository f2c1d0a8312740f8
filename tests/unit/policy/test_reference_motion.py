"""The LeRobot reference-motion provider on tiny v2.1 and v3.0 datasets built here."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from bar.policy.errors import PolicyError
from bar.policy.reference_motion import LeRobotReferenceMotion

FPS = 10
NAMES = ["elbow", "knee", "hip_pitch", "wrist"]  # not the policy's order, one extra
POLICY = ("hip_pitch", "knee", "elbow")


def frames(episode: int, count: int = 5) -> dict[str, list[object]]:
    state = [[0.1 * k + episode, -0.1 * k, 0.5 * k, 9.0] for k in range(count)]
    return {"observation.state": state, "timestamp": [k / FPS for k in range(count)],
            "frame_index": list(range(count)), "episode_index": [episode] * count}


def info(version: str, data_path: str, names: object = NAMES) -> dict[str, object]:
    return {"codebase_version": version, "fps": FPS, "chunks_size": 1000,
            "data_path": data_path,
            "features": {"observation.state": {"dtype": "float32", "shape": [4],
                                               "names": names}}}


def v2_dataset(root: Path, names: object = NAMES) -> Path:
    (root / "meta").mkdir(parents=True)
    template = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
    (root / "meta" / "info.json").write_text(json.dumps(info("v2.1", template, names)))
    for episode in (0, 1):
        path = root / template.format(episode_chunk=0, episode_index=episode)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.table(frames(episode)), path)
    return root


def v3_dataset(root: Path) -> Path:
    (root / "meta" / "episodes" / "chunk-000").mkdir(parents=True)
    template = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    (root / "meta" / "info.json").write_text(json.dumps(info("v3.0", template)))
    both = {k: frames(0)[k] + frames(1)[k] for k in frames(0)}
    path = root / template.format(chunk_index=0, file_index=0)
    path.parent.mkdir(parents=True)
    pq.write_table(pa.table(both), path)
    episodes = {"episode_index": [0, 1], "data/chunk_index": [0, 0], "data/file_index": [0, 0],
                "length": [5, 5]}
    pq.write_table(pa.table(episodes), root / "meta/episodes/chunk-000/file-000.parquet")
    return root


@pytest.mark.parametrize("build", [v2_dataset, v3_dataset], ids=["v2.1", "v3.0"])
def test_episode_positions_by_joint_name_interpolated(tmp_path: Path, build: object) -> None:
    root = build(tmp_path / "ds")  # type: ignore[operator]
    motion = LeRobotReferenceMotion(root, POLICY, episode=1)
    out = np.zeros(3)
    vel = np.zeros(3)
    motion.sample(0.25, out, vel)  # between frames 2 and 3
    # hip_pitch = 0.5 k, knee = -0.1 k, elbow = 0.1 k + 1
    np.testing.assert_allclose(out, [1.25, -0.25, 1.25])
    np.testing.assert_allclose(vel, [5.0, -1.0, 1.0])
    motion.sample(99.0, out)  # past the end: the last frame is held
    np.testing.assert_allclose(out, [2.0, -0.4, 1.4])
    assert motion.duration == pytest.approx(0.4)


def test_loop_wraps_around(tmp_path: Path) -> None:
    motion = LeRobotReferenceMotion(v2_dataset(tmp_path / "ds"), POLICY, loop=True)
    a, b = np.zeros(3), np.zeros(3)
    motion.sample(0.1, a)
    motion.sample(0.5, b)
    np.testing.assert_allclose(a, b)


def test_a_joint_the_dataset_does_not_name_is_refused(tmp_path: Path) -> None:
    with pytest.raises(PolicyError, match=r"the policy's joints \['ankle'\] are not among them"):
        LeRobotReferenceMotion(v2_dataset(tmp_path / "ds"), ("knee", "ankle"))


def test_without_names_the_width_must_match(tmp_path: Path) -> None:
    root = v2_dataset(tmp_path / "ds", names=None)
    with pytest.raises(PolicyError, match="4 values per frame and no joint names; the policy "
                                          "has 3 joints"):
        LeRobotReferenceMotion(root, POLICY)
    assert LeRobotReferenceMotion(root, ("a", "b", "c", "d")).positions.shape == (5, 4)


def test_missing_dataset_and_episode_are_clear(tmp_path: Path) -> None:
    with pytest.raises(PolicyError, match="is not a LeRobot dataset"):
        LeRobotReferenceMotion(tmp_path / "nothing", POLICY)
    with pytest.raises(PolicyError, match="episode 7 is not in meta/episodes"):
        LeRobotReferenceMotion(v3_dataset(tmp_path / "ds"), POLICY, episode=7)


def test_reference_motion_term_in_a_packer(tmp_path: Path) -> None:
    from bar.policy.metadata import ObservationTermSpec
    from bar.policy.observation import ObservationPacker
    from bar.policy.terms import Frame, TermContext

    motion = LeRobotReferenceMotion(v2_dataset(tmp_path / "ds"), POLICY)
    context = TermContext(POLICY, np.array([1.0, 0.0, 0.0]), 0.02, {"reference_motion": motion})
    spec = ObservationTermSpec(name="reference_motion", params={"relative": True})
    packer = ObservationPacker([spec], context)
    f = Frame.zeros(3)
    f.time = 0.2
    np.testing.assert_allclose(packer.pack(f)[0], [1.0 - 1.0, -0.2, 0.2], atol=1e-6)
