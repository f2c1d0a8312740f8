"""Where a policy's non-robot inputs come from: velocity command, reference motion, song.

These are deployment settings, not part of the policy: the same ONNX file can be given
another song or another dataset. Paths are relative to the robot file. The same model
configures ``rl_policy_controller.params.inputs`` (in-process tier) and
``policy_runner.inputs`` (out-of-process tier).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import Field

from bar.spec import StrictSpec


class ReferenceMotionSpec(StrictSpec):
    """A LeRobot-format dataset (v2.x or v3.0) whose episode is the reference motion."""

    dataset: str = Field(description="Dataset directory (holding meta/info.json).")
    episode: int = Field(default=0, ge=0, description="Episode index.")
    feature: str = Field(default="observation.state",
                         description="Feature holding joint positions (rad).")
    loop: bool = Field(default=False, description="Loop the episode; else hold its last frame.")


class SongSpec(StrictSpec):
    """A MIDI file turned into the keys that must be down at each instant."""

    midi: str = Field(description="MIDI file (.mid).")
    first_note: int = Field(default=21, ge=0, le=127, description="MIDI note of key 0 (A0).")
    keys: int = Field(default=88, ge=1, le=128, description="Number of keys.")
    lead_in_s: float = Field(default=0.0, ge=0, description="Seconds before the song starts.")


class PolicyInputsSpec(StrictSpec):
    """Inputs of the velocity_command, reference_motion and song_goal terms."""

    velocity_command: list[float] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3,
        description="[vx (m/s), vy (m/s), yaw rate (rad/s)] for velocity_command.",
    )
    reference_motion: ReferenceMotionSpec | None = None
    song: SongSpec | None = None


def build_providers(
    spec: PolicyInputsSpec, base_dir: Path, joint_names: tuple[str, ...], policy_dt: float
) -> dict[str, Any]:
    """Load the data sources ``spec`` names (raises :class:`~bar.policy.errors.PolicyError`)."""
    providers: dict[str, Any] = {}
    if spec.reference_motion is not None:
        from bar.policy.reference_motion import LeRobotReferenceMotion

        rm = spec.reference_motion
        providers["reference_motion"] = LeRobotReferenceMotion(
            base_dir / rm.dataset, joint_names, episode=rm.episode, feature=rm.feature,
            loop=rm.loop,
        )
    if spec.song is not None:
        from bar.policy.song import MidiSong

        s = spec.song
        providers["song"] = MidiSong(base_dir / s.midi, first_note=s.first_note, keys=s.keys,
                                     lead_in_s=s.lead_in_s)
    return providers
