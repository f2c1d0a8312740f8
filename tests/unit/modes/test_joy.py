"""JoyDecoder and binding checks: the seed's Xbox defaults, combo rules, remapping."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from bar.modes.joy import JoyDecoder, binding_problems
from bar.modes.params import JoyBindings, ModeManagerParams

A, B, X, Y, L1, R1, BACK = 0, 1, 2, 3, 4, 5, 6
PAD = 11


def pad(*held: int) -> list[int]:
    return [1 if i in held else 0 for i in range(PAD)]


@pytest.fixture
def joy() -> JoyDecoder:
    return JoyDecoder(JoyBindings())


def press_and_release(joy: JoyDecoder, *buttons: int) -> list[str]:
    fired = joy.update(pad(*buttons))
    assert joy.update(pad()) == []
    return fired


# ---------------------------------------------------------------- defaults
def test_x_is_damp_and_back_is_quit(joy: JoyDecoder) -> None:
    assert press_and_release(joy, X) == ["damp"]
    assert press_and_release(joy, BACK) == ["quit"]


@pytest.mark.parametrize("combo,intent", [
    ((L1, A), "load"), ((L1, B), "load"),
    ((R1, A), "start_remote"), ((R1, B), "start_locomotion"),
])
def test_default_combos(joy: JoyDecoder, combo: tuple[int, int], intent: str) -> None:
    assert press_and_release(joy, *combo) == [intent]


@pytest.mark.parametrize("button", [A, B, Y, L1, R1, 7, 8, 9, 10])
def test_unbound_buttons_and_half_combos_fire_nothing(joy: JoyDecoder, button: int) -> None:
    assert press_and_release(joy, button) == []


def test_default_bindings_have_no_problems() -> None:
    assert binding_problems(JoyBindings()) == []


# ------------------------------------------------------------ combo rules
@pytest.mark.parametrize("first,second", [(L1, A), (A, L1), (R1, B), (B, R1)])
def test_combo_fires_on_the_press_that_completes_it_whichever_comes_first(
    joy: JoyDecoder, first: int, second: int
) -> None:
    intent = "load" if L1 in (first, second) else "start_locomotion"
    assert joy.update(pad(first)) == []
    assert joy.update(pad(first, second)) == [intent]


def test_combo_fires_once_while_held_and_again_after_release_and_repress(
    joy: JoyDecoder,
) -> None:
    assert joy.update(pad(R1)) == []
    assert joy.update(pad(R1, A)) == ["start_remote"]
    for _ in range(5):
        assert joy.update(pad(R1, A)) == []  # held: nothing more
    assert joy.update(pad(R1)) == []  # A released
    assert joy.update(pad(R1, A)) == ["start_remote"]  # A pressed again
    assert joy.update(pad()) == []
    assert joy.update(pad(R1, A)) == ["start_remote"]  # both at once


def test_single_button_fires_once_while_held(joy: JoyDecoder) -> None:
    assert joy.update(pad(X)) == ["damp"]
    assert joy.update(pad(X)) == []
    assert joy.update(pad(X, Y)) == []  # another press does not re-fire X
    assert joy.update(pad()) == []
    assert joy.update(pad(X)) == ["damp"]


def test_reset_forgets_held_buttons(joy: JoyDecoder) -> None:
    assert joy.update(pad(X)) == ["damp"]
    joy.reset()
    assert joy.update(pad(X)) == ["damp"]


def test_combo_and_single_in_one_sample_fire_both(joy: JoyDecoder) -> None:
    assert joy.update(pad(L1, A, X)) == ["load", "damp"]


@pytest.fixture
def damp_on_a() -> JoyDecoder:
    return JoyDecoder(JoyBindings(damp_button=A))


def test_button_held_inside_a_complete_combo_fires_no_single_intent(
    damp_on_a: JoyDecoder,
) -> None:
    joy = damp_on_a
    assert joy.update(pad(L1)) == []
    assert joy.update(pad(L1, A)) == ["load"]  # A completes L1+A: load only, no damp
    assert joy.update(pad(L1, A)) == []
    assert joy.update(pad(A)) == []  # L1 released, A still held: nothing
    assert joy.update(pad()) == []
    assert joy.update(pad(A)) == ["damp"]  # A alone is damp again


def test_simultaneous_combo_press_with_a_bound_button_fires_only_the_combo(
    damp_on_a: JoyDecoder,
) -> None:
    assert damp_on_a.update(pad(L1, A)) == ["load"]
    assert damp_on_a.update(pad()) == []
    assert damp_on_a.update(pad(R1, A)) == ["start_remote"]


def test_moving_from_one_held_combo_to_another_fires_the_new_one_only(
    damp_on_a: JoyDecoder,
) -> None:
    assert damp_on_a.update(pad(L1, A)) == ["load"]
    assert damp_on_a.update(pad(R1, A)) == ["start_remote"]  # R1 completes R1+A, A held


def test_repressing_the_other_button_of_a_held_combo_fires_it_again(
    damp_on_a: JoyDecoder,
) -> None:
    joy = damp_on_a
    assert joy.update(pad(L1, A)) == ["load"]
    assert joy.update(pad(A)) == []
    assert joy.update(pad(A, L1)) == ["load"]  # L1 completes the combo again; still no damp


# --------------------------------------------------------------- remapping
def test_remapped_bindings_move_the_intents() -> None:
    joy = JoyDecoder(JoyBindings(damp_button=Y, quit_button=8, start_combo_remote=[9, 10]))
    assert press_and_release(joy, X) == []
    assert press_and_release(joy, Y) == ["damp"]
    assert press_and_release(joy, BACK) == []
    assert press_and_release(joy, 8) == ["quit"]
    assert press_and_release(joy, R1, A) == []
    assert press_and_release(joy, 9, 10) == ["start_remote"]


def test_dotted_ros_parameters_remap_the_pad() -> None:
    params = ModeManagerParams.model_validate({
        "tick_rate_hz": 25.0,
        "joy.damp_button": 3,
        "joy.quit_button": 7,
        "joy.load_combo_remote": [4, 3],
    })
    assert params.tick_rate_hz == 25.0
    assert params.joy.damp_button == 3
    assert params.joy.quit_button == 7
    assert params.joy.load_combo_remote == [4, 3]
    assert params.joy.start_combo_remote == [5, 0]  # untouched default
    joy = JoyDecoder(params.joy)
    assert press_and_release(joy, Y) == ["damp"]
    assert press_and_release(joy, X) == []
    assert press_and_release(joy, 7) == ["quit"]
    assert press_and_release(joy, L1, Y) == ["load"]  # Y inside the combo: no damp


def test_nested_joy_parameters_remap_the_pad() -> None:
    params = ModeManagerParams.model_validate({"joy": {"damp_button": 3}})
    assert params.joy.damp_button == 3
    assert press_and_release(JoyDecoder(params.joy), Y) == ["damp"]


def test_unknown_dotted_joy_parameter_is_rejected() -> None:
    with pytest.raises(ValidationError, match="damp_buton"):
        ModeManagerParams.model_validate({"joy.damp_buton": 3})


@pytest.mark.parametrize("bad", [{"joy.damp_button": -1}, {"joy.load_combo_remote": [4]},
                                 {"joy.start_combo_remote": [5, 0, 1]}])
def test_malformed_bindings_are_rejected_by_the_schema(bad: dict[str, object]) -> None:
    with pytest.raises(ValidationError):
        ModeManagerParams.model_validate(bad)


# -------------------------------------------------------------- problems
def test_binding_outside_button_count_is_flagged() -> None:
    problems = binding_problems(JoyBindings(button_count=8, damp_button=8,
                                            start_combo_locomotion=[5, 9]))
    assert ("damp_button", "button 8 is outside the pad's 8 buttons (0..7)") in problems
    assert ("start_combo_locomotion", "button 9 is outside the pad's 8 buttons (0..7)") \
        in problems
    assert len(problems) == 2


def test_two_identical_combos_with_different_intents_are_flagged() -> None:
    problems = binding_problems(JoyBindings(start_combo_remote=[0, 4]))  # = load_combo_remote
    assert len(problems) == 1
    param, message = problems[0]
    assert param == "start_combo_remote"
    assert "load_combo_remote" in message and "load" in message and "start_remote" in message


def test_two_identical_combos_with_the_same_intent_are_fine() -> None:
    assert binding_problems(JoyBindings(load_combo_locomotion=[4, 0])) == []


def test_damp_and_quit_on_one_button_is_flagged() -> None:
    problems = binding_problems(JoyBindings(damp_button=6))
    assert problems == [("quit_button", "damp_button and quit_button are both 6")]


def test_combo_of_one_button_twice_is_flagged() -> None:
    problems = binding_problems(JoyBindings(load_combo_remote=[4, 4]))
    assert [p for p, _ in problems] == ["load_combo_remote"]
    assert "two different buttons" in problems[0][1]
