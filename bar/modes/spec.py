"""The statechart as data: states that name controllers, transitions that name events.

A chart file looks like::

    statechart:
      name: mode_manager
      initial: zero_torque
      error_state: damping
      states:
        zero_torque: {controller: zero_torque_controller}
        stiff:                        # a compound state: one edge covers its children
          initial: standby
          states:
            standby: {controller: standby_controller}
      transitions:
        - {event: damp, source: stiff, target: damping}
        - {event: start_remote, source: standby, target: remote, guard: standby_finished}

``source`` is a state, a list of states, or ``any`` (every top-level state that is not
final); a compound source covers all of its children. ``kind`` says what an edge is for —
an operator ``intent``, a ``safety`` fault, a controller-manager ``fallback`` mirrored in
the chart — and diagrams draw the kinds differently.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Literal

from pydantic import Field, ValidationError

from bar.errors import ConfigError, Problem
from bar.files.pydantic_errors import validation_problems
from bar.files.yaml_source import Positions, format_path, load_yaml, parse_yaml
from bar.spec import StrictSpec

ANY = "any"


class Intent(StrEnum):
    """What an operator can ask for (joy bindings and trigger services)."""

    DAMP = "damp"
    LOAD = "load"
    START_REMOTE = "start_remote"
    START_LOCOMOTION = "start_locomotion"
    QUIT = "quit"


SAFETY_FAULT = "safety_fault"
"""Event sent by the mode manager when SafetyStatus turns non-OK."""
FALLBACK = "fallback"
"""Event sent when the controller manager fell back (once per step of the fallback chain)."""
EVENTS: tuple[str, ...] = (*(i.value for i in Intent), SAFETY_FAULT, FALLBACK)

GUARDS: dict[str, str] = {
    "standby_finished": "standby not finished",
    "safety_ok": "safety not ok",
}
"""Guards the mode manager provides → the reason given when one blocks an intent."""


class StateSpec(StrictSpec):
    """One state: an atomic state names its controller; a compound state has children."""

    controller: str | None = Field(default=None, description="Active while in this state.")
    states: dict[str, StateSpec] = Field(default_factory=dict, description="Children.")
    initial: str | None = Field(default=None, description="Initial child of a compound state.")
    final: bool = Field(default=False, description="Entering it ends the run.")
    soft: bool | None = Field(
        default=None,
        description="Default: the controller's declared kind. false makes a soft controller "
        "count as stiff (checked as such); true on a stiff controller is an error.",
    )
    description: str = ""


class TransitionSpec(StrictSpec):
    """One edge: on ``event``, from ``source`` to ``target`` if ``guard`` holds."""

    event: str
    source: str | list[str]
    target: str
    guard: str | None = Field(
        default=None, description="A guard name, or 'not <name>'; see GUARDS."
    )
    kind: Literal["intent", "safety", "fallback"] = "intent"
    description: str = ""

    @property
    def sources(self) -> list[str]:
        """``source`` as a list."""
        return [self.source] if isinstance(self.source, str) else list(self.source)


class StatechartSpec(StrictSpec):
    """A whole chart."""

    name: str = "mode_manager"
    initial: str
    error_state: str = Field(
        description="Where an exception in any statechart callback sends the chart."
    )
    states: dict[str, StateSpec]
    transitions: list[TransitionSpec]


class ChartFile(StrictSpec):
    """The top level of a chart file."""

    statechart: StatechartSpec


@dataclass(frozen=True)
class StateInfo:
    """A state of the chart with its place in the hierarchy."""

    id: str
    spec: StateSpec
    parent: str | None
    path: tuple[str | int, ...]
    """Key path of the state in the chart file."""

    @property
    def is_compound(self) -> bool:
        """Whether it has children."""
        return bool(self.spec.states)


class Chart:
    """A validated :class:`StatechartSpec` with lookups the builder and checks need."""

    def __init__(self, spec: StatechartSpec, positions: Positions | None = None) -> None:
        self.spec = spec
        self.positions = positions or Positions("<chart>")
        self.states: dict[str, StateInfo] = {}
        self._collect(spec.states, None, ("statechart", "states"))

    def _collect(
        self, states: dict[str, StateSpec], parent: str | None, path: tuple[str | int, ...]
    ) -> None:
        for sid, st in states.items():
            self.states[sid] = StateInfo(sid, st, parent, (*path, sid))
            self._collect(st.states, sid, (*path, sid, "states"))

    def top_level(self) -> list[str]:
        """Top-level state ids."""
        return list(self.spec.states)

    def leaves(self) -> list[str]:
        """Atomic state ids, in file order."""
        return [s for s, info in self.states.items() if not info.is_compound]

    def ancestors(self, sid: str) -> list[str]:
        """``sid`` and its parents, innermost first."""
        out = []
        cur: str | None = sid
        while cur is not None:
            out.append(cur)
            cur = self.states[cur].parent
        return out

    def descendants(self, sid: str) -> Iterator[str]:
        """``sid`` and everything inside it."""
        yield sid
        for child in self.states[sid].spec.states:
            yield from self.descendants(child)

    def entry_leaf(self, sid: str) -> str:
        """The atomic state entered when entering ``sid`` (following initial children)."""
        info = self.states[sid]
        while info.is_compound:
            child = info.spec.initial or next(iter(info.spec.states))
            info = self.states[child]
        return info.id

    def controller_of(self, sid: str) -> str | None:
        """The controller active in atomic state ``sid``."""
        return self.states[self.entry_leaf(sid)].spec.controller

    def expand_sources(self, transition: TransitionSpec) -> list[str]:
        """The declared sources, with ``any`` → every non-final top-level state."""
        out: list[str] = []
        for s in transition.sources:
            if s == ANY:
                out += [t for t in self.top_level() if not self.states[t].spec.final]
            else:
                out.append(s)
        return out

    def transitions_from(self, leaf: str, event: str) -> list[TransitionSpec]:
        """Transitions that ``event`` can take from atomic state ``leaf``, innermost first."""
        chain = self.ancestors(leaf)
        found: list[tuple[int, TransitionSpec]] = []
        for t in self.spec.transitions:
            if t.event != event:
                continue
            for src in self.expand_sources(t):
                if src in chain:
                    found.append((chain.index(src), t))
                    break
        return [t for _, t in sorted(found, key=lambda pair: pair[0])]

    def problem(self, path: tuple[str | int, ...], message: str) -> Problem:
        """A :class:`Problem` located at ``path`` of the chart file."""
        return Problem(self.positions.lookup(path), format_path(path), message)

    def transition_path(self, index: int) -> tuple[str | int, ...]:
        """Key path of transition ``index``."""
        return ("statechart", "transitions", index)


def parse_guard(guard: str) -> tuple[str, bool]:
    """``"not safety_ok"`` → ("safety_ok", False); ``"standby_finished"`` → (…, True)."""
    words = guard.split()
    if len(words) == 2 and words[0] == "not":
        return words[1], False
    return guard.strip(), True


def _chart_from(data: object, positions: Positions) -> Chart:
    try:
        spec = ChartFile.model_validate(data).statechart
    except ValidationError as exc:
        raise ConfigError(validation_problems(exc, data, positions, (), ChartFile)) from None
    return Chart(spec, positions)


def load_chart(path: str | Path) -> Chart:
    """Read and schema-check a chart file (semantic checks: :mod:`bar.modes.checks`)."""
    data, positions = load_yaml(path)
    return _chart_from(data, positions)


def parse_chart(text: str, file: str = "<chart>") -> Chart:
    """Parse a chart from YAML text."""
    data, positions = parse_yaml(text, file)
    return _chart_from(data, positions)
