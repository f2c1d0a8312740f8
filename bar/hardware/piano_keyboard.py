"""A piano keyboard for MuJoCo, generated from real key geometry.

:func:`keyboard_mjcf` writes the keyboard as MJCF ``<worldbody>`` bodies: one body per key,
hinged at its back edge (axis across the keyboard) so that its front goes down, with

* a **stop** — the joint range [0, travel]: 0 is the rest position (the key lies on it),
  ``travel`` is the key bottoming out (10 mm at the front);
* a **return spring** — joint stiffness with a spring reference below the range, so a key
  rests on its upper stop with a preload and comes back up when released;
* a **collision box** a hand can press (``contype`` 2, ``conaffinity`` 1: robot geoms,
  contype 1, touch it; keys do not touch each other).

Geometry (standard piano, in metres): the octave is 7 white keys over 164.5 mm, so a white
key is 23.5 mm wide (22.5 mm of key and a 1 mm gap) and 150 mm long; black keys are
13.7 mm wide, 95 mm long and stand 12 mm above the white keys. Black keys sit where the
back of the keyboard is divided equally: C–E (3 whites) into 5 equal parts, F–B (4
whites) into 7 — the usual layout, so C♯ sits a little left of the C/D boundary and D♯ a
little right of D/E. Key joints are named ``key_<MIDI note>`` (``key_60`` is middle C); a
key is pressed at half its travel (RoboPianist's and mjlab's convention).

The keyboard is laid out for a player facing +x: low notes at +y (the player's left), the
keys' front edge (nearest the player) at ``front_x``, the white keys' top at ``top_z``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

WHITE_PITCH = 0.0235
"""Centre-to-centre distance of white keys (164.5 mm / 7)."""
WHITE_GAP = 0.001
WHITE_LENGTH = 0.150
WHITE_HEIGHT = 0.022
BLACK_WIDTH = 0.0137
BLACK_LENGTH = 0.095
BLACK_HEIGHT = 0.012
"""How far a black key's top stands above the white keys' top."""
KEY_TRAVEL = 0.010
"""How far a key's front goes down before it bottoms out, m."""
PRESS_FRACTION = 0.5
"""A key is pressed at this fraction of its travel."""
KEY_NAME_PREFIX = "key_"

WHITE_IN_OCTAVE = (0, 2, 4, 5, 7, 9, 11)
# Black key centres, in white-key pitches from the left edge of their octave's C:
# C-E divided into 5 equal parts at the back (centres at 1.5 and 3.5 fifths of 3 whites),
# F-B into 7 (centres at 1.5, 3.5, 5.5 sevenths of 4 whites, from F's left edge at 3).
BLACK_CENTRES = {1: 1.5 * 3 / 5, 3: 3.5 * 3 / 5, 6: 3 + 1.5 * 4 / 7, 8: 3 + 3.5 * 4 / 7,
                 10: 3 + 5.5 * 4 / 7}


def is_black(note: int) -> bool:
    """Whether MIDI ``note`` is a black key."""
    return note % 12 not in WHITE_IN_OCTAVE


def key_joint_name(note: int) -> str:
    """``key_60`` for middle C."""
    return f"{KEY_NAME_PREFIX}{note}"


@dataclass(frozen=True)
class Key:
    """One key: where its top surface is and how it moves."""

    note: int
    black: bool
    centre_y: float
    """Across the keyboard, m (low notes at +y)."""
    front_x: float
    back_x: float
    top_z: float
    width: float
    travel_angle: float
    """The joint's range, rad: the front goes down by KEY_TRAVEL."""

    @property
    def length(self) -> float:
        """Front to back, m."""
        return self.back_x - self.front_x


@dataclass(frozen=True)
class KeyboardLayout:
    """A range of keys placed in the world."""

    first_note: int = 48
    last_note: int = 72
    front_x: float = 0.26
    top_z: float = 0.88
    centre_note: int = 60
    """The note whose white key (or boundary, for a black key) sits at y = 0."""
    key_mass: float = 0.05
    spring_stiffness: float = 1.0
    """N m/rad at the hinge."""
    spring_preload: float = 0.1
    """The spring reference sits this far (rad) above the rest stop: the key's preload."""
    key_damping: float = 0.02
    keys: list[Key] = field(default_factory=list, init=False, compare=False)

    def __post_init__(self) -> None:
        if not 0 <= self.first_note <= self.last_note <= 127:
            raise ValueError(f"keyboard notes {self.first_note}..{self.last_note}: need "
                             "0 <= first_note <= last_note <= 127")
        if is_black(self.first_note) or is_black(self.last_note):
            raise ValueError("a keyboard starts and ends on white keys")
        origin = self._white_position(self.centre_note)
        keys = self.keys
        back = self.front_x + WHITE_LENGTH
        for note in range(self.first_note, self.last_note + 1):
            pos = self._white_position(note) - origin  # in white pitches, rightwards
            y = -pos * WHITE_PITCH
            if is_black(note):
                length = BLACK_LENGTH
                keys.append(Key(note, True, y, back - length, back,
                                self.top_z + BLACK_HEIGHT, BLACK_WIDTH, KEY_TRAVEL / length))
            else:
                keys.append(Key(note, False, y, self.front_x, back, self.top_z,
                                WHITE_PITCH - WHITE_GAP, KEY_TRAVEL / WHITE_LENGTH))

    @staticmethod
    def _white_position(note: int) -> float:
        """The key's centre in white-key pitches from C0's left edge (a float for black keys)."""
        octave, pitch = divmod(note, 12)
        if pitch in WHITE_IN_OCTAVE:
            return octave * 7 + WHITE_IN_OCTAVE.index(pitch) + 0.5
        return octave * 7 + BLACK_CENTRES[pitch]

    def key(self, note: int) -> Key:
        """The key of MIDI ``note``; KeyError if it is not on this keyboard."""
        if not self.first_note <= note <= self.last_note:
            raise KeyError(f"note {note} is not on the keyboard "
                           f"({self.first_note}..{self.last_note})")
        return self.keys[note - self.first_note]

    @property
    def key_count(self) -> int:
        """How many keys."""
        return len(self.keys)


def keyboard_mjcf(layout: KeyboardLayout) -> str:
    """The keyboard's ``<default>``, ``<asset>`` and ``<worldbody>`` MJCF elements.

    Joint ranges are in radians: the model including them needs ``<compiler angle="radian"/>``
    (bar_lite.xml has it).
    """
    lines = [
        "  <default>",
        '    <default class="piano_key">',
        f'      <joint type="hinge" axis="0 -1 0" stiffness="{layout.spring_stiffness:g}" '
        f'springref="{-layout.spring_preload:g}" damping="{layout.key_damping:g}" '
        'armature="0.001" limited="true"/>',
        '      <geom type="box" contype="2" conaffinity="1" condim="3" friction="0.6 0.02 '
        '0.001" solref="0.005 1"/>',
        "    </default>",
        "  </default>",
        "  <asset>",
        '    <material name="piano_white" rgba="0.95 0.95 0.92 1"/>',
        '    <material name="piano_black" rgba="0.08 0.08 0.08 1"/>',
        '    <material name="piano_case" rgba="0.25 0.15 0.1 1"/>',
        "  </asset>",
        "  <worldbody>",
    ]
    keys = layout.keys
    y_max = max(k.centre_y for k in keys) + WHITE_PITCH / 2
    y_min = min(k.centre_y for k in keys) - WHITE_PITCH / 2
    back = layout.front_x + WHITE_LENGTH
    bed = layout.top_z - WHITE_HEIGHT
    # The case: visual only (keys rest on their joint stops, not on the case).
    lines.append(
        f'    <geom name="piano_case" type="box" contype="0" conaffinity="0" '
        f'material="piano_case" pos="{(layout.front_x + back) / 2 + 0.02:.5f} '
        f'{(y_max + y_min) / 2:.5f} {bed - 0.01:.5f}" size="{WHITE_LENGTH / 2 + 0.03:.5f} '
        f'{(y_max - y_min) / 2 + 0.02:.5f} 0.01"/>')
    for k in keys:
        height = WHITE_HEIGHT
        # Body frame at the hinge: the key's back edge, at its top surface's height.
        name = key_joint_name(k.note)
        lines.append(f'    <body name="{name}" pos="{k.back_x:.5f} {k.centre_y:.5f} '
                     f'{k.top_z:.5f}">')
        lines.append(f'      <joint name="{name}" class="piano_key" range="0 '
                     f'{k.travel_angle:.6f}"/>')
        lines.append(f'      <geom name="{name}" class="piano_key" '
                     f'material="piano_{"black" if k.black else "white"}" '
                     f'pos="{-k.length / 2:.5f} 0 {-height / 2:.5f}" '
                     f'size="{k.length / 2:.5f} {k.width / 2:.5f} {height / 2:.5f}" '
                     f'mass="{layout.key_mass:g}"/>')
        lines.append("    </body>")
    lines.append("  </worldbody>")
    return "\n".join(lines) + "\n"


def scene_mjcf(robot_file: str, layout: KeyboardLayout, model_name: str = "bar_lite_piano") -> str:
    """A whole scene: the robot's MJCF file included as it is, and the keyboard."""
    return (
        "<!-- Generated by scripts/build_piano_scene.py from bar.hardware.piano_keyboard: do "
        "not edit. -->\n"
        f'<mujoco model="{model_name}">\n'
        f'  <include file="{robot_file}"/>\n'
        f"{keyboard_mjcf(layout)}"
        "</mujoco>\n"
    )
