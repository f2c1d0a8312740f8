"""Build bar_lite's piano player: a plan of the song as a LeRobot dataset, and its ONNX policy.

The player is NOT learned. For every note of configs/songs/ode_to_joy.mid the hand that
plays it (right: notes from middle C up; left: below) gets two targets for the corner of
its hand — *above* the key (2 cm over its top) and *on* it (12 mm below the top: the key
bottoms out at 10 mm, so the hand holds it on its stop) — timed to the note: down at
note-on, up at note-off, over to the next key in between. Joint targets come from inverse
kinematics on the MuJoCo scene with mink (a position task on the hand's corner, an
orientation task that tips the hand forward and rolls it 45° so that only one corner
touches, a posture task towards the piano-ready pose, legs and waist frozen), plus the
gravity torque over the stiffness so that the PD law holds the arm where IK put it.

The plan is then played once in plain MuJoCo with the same PD law, policy period and
gains, and the key presses are scored as the piano runner scores them (printed; a
timing-correction pass that shifted each note by its measured lag was tried and scored
lower, so there is none).

It writes

* ``configs/songs/ode_to_joy_plan/`` — a LeRobot v2.1 dataset, one episode of 50 fps
  frames of the 23 joint targets (``observation.state``, named by joint);
* ``configs/policies/piano_player.onnx`` — a linear policy observing ``reference_motion``
  (23, relative to the piano-ready pose) and ``song_goal`` (25 keys, zero weights: the plan
  already follows the song; the term is there so that the PianoPolicyRunner's contract is
  the real one), whose action is the reference: position = pose + 1 · action.

Run from the repository root (after scripts/build_piano_scene.py); ``--check`` exits 1 if
a shipped file differs from what this script builds.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from bar.config import load_config
from bar.hardware.piano_keyboard import PRESS_FRACTION, KeyboardLayout
from bar.hardware.piano_sensor import KeyboardSensor
from bar.policy.build import mlp_policy
from bar.policy.metadata import METADATA_KEY, PolicyMetadata
from bar.policy.song import MidiSong

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "bar_lite_piano.yaml"
MODEL = ROOT / "configs" / "models" / "bar_lite_piano.xml"
SONG = ROOT / "configs" / "songs" / "ode_to_joy.mid"
DATASET = ROOT / "configs" / "songs" / "ode_to_joy_plan"
POLICY = ROOT / "configs" / "policies" / "piano_player.onnx"
sys.path.insert(0, str(ROOT / "scripts"))
from build_piano_scene import LAYOUT  # noqa: E402

POLICY_DT = 0.02
FPS = 50
LEAD_IN_S = 1.5
"""Song time 0 is this long after the episode starts (the hands move from the ready pose)."""
HOVER = 0.03
PRESS = 0.009
TIP_PITCH = np.radians(15.0)
"""The hand points forward and this far down."""
HAND_ROLL = np.radians(45.0)
CORNER = {"left": (-0.04, 0.015, -0.09), "right": (-0.04, -0.015, -0.09)}
"""The point of the hand that presses, in the wrist link's frame (a corner of the hand box)."""
ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll")
SPLIT_NOTE = 60
"""Notes from here up are the right hand's."""
TARGET_X = LAYOUT.front_x + 0.018
"""Where along the key the hand presses: 18 mm from the front, well in front of the black keys."""


def _hand_rotation(side: str) -> NDArray[np.float64]:
    """The wrist link's wanted orientation: tip forward-down, rolled so one corner is lowest.

    The left hand's is the right's mirrored in the sagittal plane (M R M, M = diag(1, −1, 1)).
    """
    tip = np.array([np.cos(TIP_PITCH), 0.0, -np.sin(TIP_PITCH)])
    ez = -tip  # the hand runs along the link's -z
    down = np.array([0.0, 0.0, -1.0])
    u = down - down.dot(ez) * ez
    u /= np.linalg.norm(u)
    w = np.cross(ez, u)
    c, s = np.cos(HAND_ROLL), -np.sin(HAND_ROLL)
    # u = -c ex + s ey and w = ez x u = -c ey - s ex, solved for ex, ey:
    ex = -c * u - s * w
    ey = s * u - c * w
    rotation = np.column_stack([ex, ey, ez])
    if side == "left":
        mirror = np.diag([1.0, -1.0, 1.0])
        rotation = mirror @ rotation @ mirror
    return rotation


class Planner:
    """IK on the scene, and the PD simulation that checks the plan."""

    def __init__(self) -> None:
        import mink

        self.loaded = load_config(CONFIG)
        self.joints = list(self.loaded.robot.joint_names)
        standby = self.loaded.params["standby_controller"]
        self.ready = np.asarray(standby.pose_segments[max(standby.pose_segments)], dtype=float)  # type: ignore[attr-defined]
        spec = mujoco.MjSpec.from_file(str(MODEL))
        for side, corner in CORNER.items():
            site = spec.body(f"{side}_wrist_roll_link").add_site()
            site.name = f"{side}_press"
            site.pos = list(corner)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = np.array([m.joint(j).qposadr[0] for j in self.joints])
        self.dadr = np.array([m.joint(j).dofadr[0] for j in self.joints])
        q0 = m.qpos0.copy()
        q0[self.qadr] = self.ready
        self.configuration = mink.Configuration(m, q0)
        arm_dofs = {int(m.joint(f"{s}_{a}").dofadr[0]) for s in CORNER for a in ARM}
        frozen = [d for d in range(m.nv) if d not in arm_dofs]
        self.constraints = [mink.DofFreezingTask(m, dof_indices=frozen)]
        self.limits = [mink.ConfigurationLimit(m)]
        self.tasks = {side: mink.FrameTask(f"{side}_press", "site", position_cost=10.0,
                                           orientation_cost=0.3, lm_damping=1e-3)
                      for side in CORNER}
        self.posture = mink.PostureTask(m, cost=1e-2)
        self.posture.set_target(q0)
        self._mink = mink
        self.rest = {side: self.corner(self.ready, side) for side in CORNER}
        """Where each hand's corner is in the ready pose (its target while the other plays)."""

    def solve(self, targets: dict[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        """Robot joint positions putting each hand's corner on its target (IK, warm-started)."""
        mink = self._mink
        for side, point in targets.items():
            self.tasks[side].set_target(mink.SE3.from_rotation_and_translation(
                mink.SO3.from_matrix(_hand_rotation(side)), point))
        config = self.configuration
        tasks = [*self.tasks.values(), self.posture]
        for _ in range(60):
            v = mink.solve_ik(config, tasks, 0.1, "daqp", damping=1e-3, limits=self.limits,
                              constraints=self.constraints)
            config.integrate_inplace(v, 0.1)
            if np.linalg.norm(v) < 1e-4:
                break
        return config.q[self.qadr].copy()

    def corner(self, q: NDArray[np.float64], side: str) -> NDArray[np.float64]:
        """Where a hand's corner is at robot pose ``q``."""
        d = self.data
        d.qpos[:] = self.model.qpos0
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, d)
        return d.site(f"{side}_press").xpos.copy()

    def gravity_offset(self, q: NDArray[np.float64],
                       kp: NDArray[np.float64]) -> NDArray[np.float64]:
        """q* − q that makes the PD law hold q against gravity: qfrc_bias(q) / kp."""
        d = self.data
        d.qpos[:] = self.model.qpos0
        d.qpos[self.qadr] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.model, d)
        return d.qfrc_bias[self.dadr] / kp


def hand_of(note: int) -> str:
    """Which hand plays ``note``."""
    return "right" if note >= SPLIT_NOTE else "left"


def key_target(layout: KeyboardLayout, note: int, height: float) -> NDArray[np.float64]:
    """A point over the key's pressing spot, ``height`` above its top (negative: below)."""
    key = layout.key(note)
    return np.array([max(TARGET_X, key.front_x + 0.01), key.centre_y, key.top_z + height])


def waypoints(song: MidiSong, side: str) -> list[tuple[float, int, float]]:
    """(episode time, note, height) knots of one hand: above, on, on, above per note."""
    knots: list[tuple[float, int, float]] = []
    notes = sorted((float(s), int(k) + song.first_note, float(e), i)
                   for i, (s, k, e) in enumerate(zip(song.starts, song.key_index, song.ends,
                                                     strict=True)))
    mine = [n for n in notes if hand_of(n[1]) == side]
    if not mine:
        return knots
    knots.append((0.0, -1, 0.0))  # the ready pose
    for k, (start, note, end, _) in enumerate(mine):
        on = LEAD_IN_S + start
        off = LEAD_IN_S + end
        gap = on - (knots[-1][0] if k else 0.5)
        approach = min(0.15, max(0.04, 0.5 * gap))
        knots.append((on - approach, note, HOVER))
        knots.append((on, note, -PRESS))
        knots.append((max(off - 0.05, on + 0.02), note, -PRESS))
        knots.append((off + 0.05, note, HOVER))
    return knots


def interpolate(knots: list[tuple[float, NDArray[np.float64]]], times: NDArray[np.float64]
                ) -> NDArray[np.float64]:
    """Joint targets at ``times``: smooth (cosine) between knots, held after the last."""
    t = np.array([k[0] for k in knots])
    q = np.array([k[1] for k in knots])
    out = np.empty((len(times), q.shape[1]))
    for i, time in enumerate(times):
        j = int(np.searchsorted(t, time, side="right")) - 1
        if j < 0:
            out[i] = q[0]
        elif j >= len(t) - 1:
            out[i] = q[-1]
        else:
            w = (time - t[j]) / (t[j + 1] - t[j]) if t[j + 1] > t[j] else 1.0
            w = 0.5 - 0.5 * np.cos(np.pi * w)
            out[i] = q[j] + w * (q[j + 1] - q[j])
    return out


def plan(planner: Planner, song: MidiSong, layout: KeyboardLayout, kp: NDArray[np.float64]
         ) -> NDArray[np.float64]:
    """Joint targets at every frame."""
    duration = LEAD_IN_S + song.duration + 1.0
    times = np.arange(round(duration * FPS) + 1) / FPS
    targets = np.tile(planner.ready, (len(times), 1))
    for side in CORNER:
        knots = waypoints(song, side)
        if not knots:
            continue
        solved: list[tuple[float, NDArray[np.float64]]] = []
        other = "left" if side == "right" else "right"
        for t, note, height in knots:
            if note < 0:
                solved.append((t, planner.ready.copy()))
                continue
            q = planner.solve({side: key_target(layout, note, height),
                               other: planner.rest[other]})
            solved.append((t, q + planner.gravity_offset(q, kp)))
        cols = [planner.joints.index(f"{side}_{a}") for a in ARM]
        targets[:, cols] = interpolate(solved, times)[:, cols]
    return targets


def simulate(planner: Planner, targets: NDArray[np.float64], kp: NDArray[np.float64],
             kd: NDArray[np.float64], effort: NDArray[np.float64]) -> tuple[
                 NDArray[np.float64], NDArray[np.float64]]:
    """Play ``targets`` (one row per policy step) with the PD law; key depressions per step."""
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    d = mujoco.MjData(m)
    qadr = np.array([m.joint(j).qposadr[0] for j in planner.joints])
    dadr = np.array([m.joint(j).dofadr[0] for j in planner.joints])
    acts = np.array([m.actuator(j).id for j in planner.joints])
    d.qpos[qadr] = planner.ready
    mujoco.mj_forward(m, d)
    keys = KeyboardSensor(m, d)
    substeps = round(POLICY_DT / m.opt.timestep)
    depth = np.zeros((len(targets), len(keys)))
    times = np.arange(len(targets)) * POLICY_DT
    for i, target in enumerate(targets):
        depth[i] = keys.read()
        for _ in range(substeps):
            tau = kp * (target - d.qpos[qadr]) - kd * d.qvel[dadr]
            d.ctrl[acts] = np.clip(tau, -effort, effort)
            mujoco.mj_step(m, d)
    return times, depth


def score(song: MidiSong, times: NDArray[np.float64], depth: NDArray[np.float64]) -> float:
    """F1 of the key presses against the song, as the piano runner counts it."""
    tp = fp = fn = 0
    for t, row in zip(times, depth, strict=True):
        goal = song.goal(t)
        down = row >= PRESS_FRACTION
        tp += int(np.count_nonzero(goal & down))
        fp += int(np.count_nonzero(down & ~goal))
        fn += int(np.count_nonzero(goal & ~down))
    return 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else 0.0


def gains(planner: Planner) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """K_p and K_d of the player: the standby gains, stiffer on the arms."""
    standby = planner.loaded.params["standby_controller"]
    kp = np.asarray(standby.target_stiffness, dtype=float)  # type: ignore[attr-defined]
    kd = np.asarray(standby.target_damping, dtype=float)  # type: ignore[attr-defined]
    arm_kp = dict(zip(ARM, (150.0, 150.0, 100.0, 120.0, 30.0), strict=True))
    arm_kd = dict(zip(ARM, (3.0, 3.0, 2.0, 2.5, 0.6), strict=True))
    for i, j in enumerate(planner.joints):
        for a in ARM:
            if j.endswith(a) and (j.startswith("left_") or j.startswith("right_")):
                kp[i], kd[i] = arm_kp[a], arm_kd[a]
    return kp, kd


def dataset_files(joints: list[str], targets: NDArray[np.float64]) -> dict[str, bytes]:
    """A LeRobot v2.1 dataset of one episode: relative path → bytes."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = len(targets)
    table = pa.table({
        "observation.state": pa.array(targets.astype(np.float32).tolist(),
                                      type=pa.list_(pa.float32(), len(joints))),
        "timestamp": pa.array((np.arange(n) / FPS).astype(np.float32)),
        "frame_index": pa.array(np.arange(n, dtype=np.int64)),
        "episode_index": pa.array(np.zeros(n, dtype=np.int64)),
        "index": pa.array(np.arange(n, dtype=np.int64)),
        "task_index": pa.array(np.zeros(n, dtype=np.int64)),
    })
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    scalar = {"shape": [1], "names": None}
    info = {
        "codebase_version": "v2.1", "robot_type": "bar_lite", "total_episodes": 1,
        "total_frames": n, "total_tasks": 1, "total_videos": 0, "total_chunks": 1,
        "chunks_size": 1000, "fps": FPS, "splits": {"train": "0:1"},
        "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
        "video_path": None,
        "features": {
            "observation.state": {"dtype": "float32", "shape": [len(joints)],
                                  "names": list(joints)},
            "timestamp": {"dtype": "float32", **scalar},
            "frame_index": {"dtype": "int64", **scalar},
            "episode_index": {"dtype": "int64", **scalar},
            "index": {"dtype": "int64", **scalar},
            "task_index": {"dtype": "int64", **scalar},
        },
    }
    task = "play the opening of Ode to Joy (planned by scripts/build_piano_player.py)"
    return {
        "meta/info.json": (json.dumps(info, indent=2) + "\n").encode(),
        "meta/tasks.jsonl": (json.dumps({"task_index": 0, "task": task}) + "\n").encode(),
        "meta/episodes.jsonl": (json.dumps({"episode_index": 0, "tasks": [task],
                                            "length": n}) + "\n").encode(),
        "data/chunk-000/episode_000000.parquet": buf.getvalue(),
    }


def policy_bytes(planner: Planner, song: MidiSong, kp: NDArray[np.float64],
                 kd: NDArray[np.float64]) -> bytes:
    """The linear policy: action = reference − pose (relative reference), song goal unused."""
    joints = planner.joints
    n = len(joints)
    meta = PolicyMetadata(
        joint_names=joints,
        default_joint_position=[float(x) for x in planner.ready],
        action_scale=[1.0] * n,
        stiffness=[float(x) for x in kp],
        damping=[float(x) for x in kd],
        policy_dt=POLICY_DT,
        observations=[
            {"name": "reference_motion", "params": {"relative": True}},
            {"name": "song_goal", "params": {"lookahead": 0, "first_note": song.first_note,
                                             "keys": song.keys}},
        ],
        description=("bar piano player: NOT learned. It plays the planned reference motion "
                     "(scripts/build_piano_player.py); the song goal is observed with zero "
                     "weights."),
    )
    w = np.zeros((n + song.keys, n))
    w[:n, :n] = np.eye(n)
    model = mlp_policy([(w, np.zeros(n))], clip=3.0, metadata={METADATA_KEY: meta.to_json()})
    return model.SerializeToString()  # type: ignore[attr-defined,no-any-return]


def build() -> tuple[dict[Path, bytes], float]:
    """Every output file and the planner's own F1 of the final plan."""
    planner = Planner()
    song = MidiSong(SONG, LAYOUT.first_note, LAYOUT.key_count)
    kp, kd = gains(planner)
    effort = np.array([j.effort_limit for j in planner.loaded.robot.joints])
    targets = plan(planner, song, LAYOUT, kp)
    times, depth = simulate(planner, targets, kp, kd, effort)
    shifted = MidiSong(SONG, LAYOUT.first_note, LAYOUT.key_count, lead_in_s=LEAD_IN_S)
    f1 = score(shifted, times, depth)
    files = {DATASET / rel: data for rel, data in dataset_files(planner.joints, targets).items()}
    files[POLICY] = policy_bytes(planner, song, kp, kd)
    return files, f1


def same_content(path: Path, data: bytes) -> bool:
    """Whether the file at ``path`` holds ``data``; a Parquet file by its table and schema,
    since each pyarrow release writes its own version into the bytes (``created_by``)."""
    shipped = path.read_bytes()
    if shipped == data or path.suffix != ".parquet":
        return shipped == data
    import pyarrow.parquet as pq

    try:
        shipped_table, built = pq.read_table(io.BytesIO(shipped)), pq.read_table(io.BytesIO(data))
    except Exception:  # not Parquet at all: it differs
        return False
    return bool(shipped_table.equals(built, check_metadata=True))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if a shipped file is not what this script builds")
    args = parser.parse_args()
    files, f1 = build()
    stale = 0
    for path, data in files.items():
        name = path.relative_to(ROOT)
        if args.check:
            same = path.is_file() and same_content(path, data)
            stale += not same
            print(f"{name}: {'up to date' if same else 'differs; rebuild it'}")
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        print(f"wrote {name}")
    if not args.check:
        print(f"planner's own F1 (plain MuJoCo, same PD law): {f1:.3f}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
