"""Motor presets: real actuators' peak torque and speed, and the rule that matches a joint."""

from __future__ import annotations

import pytest

from bar.hardware.mit.motors import PRESETS as MIT_MODELS
from bar.hardware.motor_presets import FAMILIES, MOTOR_PRESETS, match_preset, presets_named


def test_the_smallest_preset_whose_peak_torque_covers_the_effort_is_matched() -> None:
    assert match_preset(139.0).name == "G1_7520_22"  # exactly its peak torque
    assert match_preset(130.0).name == "G1_7520_22"  # RobStride RS04 (120) does not cover 130
    assert match_preset(88.0).name == "G1_7520_14"


def test_among_presets_of_one_peak_torque_the_slowest_is_matched() -> None:
    # 40 N m: Unitree H1's ankle motor (9 rad/s) and Damiao's DM8006 (45 rad/s, MIT range).
    assert {p.name for p in MOTOR_PRESETS.values() if p.peak_torque == 40.0} >= {
        "H1_ankle", "DM8006"}
    assert match_preset(40.0).name == "H1_ankle"
    assert match_preset(60.0).name == "T1_knee"  # not RobStride's RS03 (20 rad/s)


def test_no_preset_covers_an_effort_above_the_strongest_or_a_missing_one() -> None:
    strongest = max(p.peak_torque for p in MOTOR_PRESETS.values())
    assert match_preset(strongest) is not None
    assert match_preset(strongest + 1) is None
    assert match_preset(0.0) is None and match_preset(float("nan")) is None


def test_a_family_matches_among_its_own_presets_only() -> None:
    damiao = FAMILIES["damiao"]
    assert {p.family for p in damiao} == {"damiao"}
    assert match_preset(50.0, damiao).name == "DM8009"
    assert match_preset(250.0, damiao) is None


def test_mit_motor_presets_are_the_ranges_bar_encodes_frames_with() -> None:
    for name in ("DM4310", "DM4340", "DM8009", "DM10010L", "AK80-9", "AK10-9", "MINI_CHEETAH"):
        preset, model = MOTOR_PRESETS[name], MIT_MODELS[name]
        assert (preset.peak_torque, preset.max_velocity) == (model.torque_max,
                                                             model.velocity_max)


def test_every_preset_is_physical_and_says_where_its_figures_come_from() -> None:
    for preset in MOTOR_PRESETS.values():
        assert preset.peak_torque > 0 and 0 < preset.max_velocity <= 100, preset
        assert preset.source and preset.family in FAMILIES


@pytest.mark.parametrize(("name", "count"), [("dm8009", 1), ("G1_4010", 1), ("unitree_g1", 5),
                                              ("robstride", 5), ("nope", None)])
def test_a_name_is_a_preset_or_a_family_whatever_its_case(name: str, count: int | None) -> None:
    found = presets_named(name)
    assert (None if found is None else len(found)) == count
