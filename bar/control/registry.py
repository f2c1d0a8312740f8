"""Controller types by name, like pluginlib: ``bar/StandbyController`` → class.

Built-in controllers register themselves; third-party packages add theirs through the
``bar.controllers`` entry-point group::

    [project.entry-points."bar.controllers"]
    "acme/WaveController" = "acme_bar.wave:WaveController"

Each class declares its :class:`~bar.control.controller.ControllerKind`;
:meth:`ControllerRegistry.kind` reads it without creating a controller, which is how the
validator and the supervisor tell soft from stiff.
"""

from __future__ import annotations

import importlib.metadata
import logging

from bar.control.controller import ControllerInterface, ControllerKind
from bar.errors import BarError
from bar.suggest import closest, did_you_mean

ENTRY_POINT_GROUP = "bar.controllers"
log = logging.getLogger(__name__)


class UnknownControllerType(BarError):
    """No controller type of that name; the message names the closest known ones."""

    def __init__(self, type_name: str, known: list[str]) -> None:
        super().__init__(f"unknown controller type {type_name!r}{did_you_mean(type_name, known)} "
                         f"Known types: {known}")
        self.type_name = type_name
        self.known = known
        self.suggestion = closest(type_name, known)


class ControllerRegistry:
    """Maps type names to controller classes."""

    def __init__(self) -> None:
        self._types: dict[str, type[ControllerInterface]] = {}
        self._entry_points_loaded = False

    def register(self, type_name: str, cls: type[ControllerInterface]) -> None:
        """Add a type; names look like ``package/ClassName``."""
        if "/" not in type_name:
            raise ValueError(f"controller type {type_name!r} must look like 'package/ClassName'")
        self._types[type_name] = cls

    def _load_entry_points(self) -> None:
        if self._entry_points_loaded:
            return
        self._entry_points_loaded = True
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            try:
                cls = ep.load()
            except Exception as exc:  # a broken plugin must not hide the others
                log.warning("controller plugin %s (%s) failed to load: %s", ep.name, ep.value, exc)
                continue
            if isinstance(cls, type) and issubclass(cls, ControllerInterface):
                self._types.setdefault(ep.name, cls)
            else:
                log.warning("controller plugin %s is not a ControllerInterface", ep.name)

    def names(self) -> list[str]:
        """Every known type name, sorted."""
        self._load_entry_points()
        return sorted(self._types)

    def resolve(self, type_name: str) -> type[ControllerInterface]:
        """The class for ``type_name``; raises :class:`UnknownControllerType`."""
        self._load_entry_points()
        try:
            return self._types[type_name]
        except KeyError:
            raise UnknownControllerType(type_name, self.names()) from None


    def kind(self, type_name: str) -> ControllerKind:
        """What ``type_name`` declares itself to be (``STIFF`` if it declares nothing).

        Raises :class:`UnknownControllerType` for an unknown name; callers that judge an
        unvalidated file treat that as stiff too (see :meth:`kind_or_stiff`).
        """
        return controller_kind(self.resolve(type_name))

    def kind_or_stiff(self, type_name: str) -> ControllerKind:
        """:meth:`kind`, or ``STIFF`` for a type nobody registered: unknown means dangerous."""
        try:
            return self.kind(type_name)
        except UnknownControllerType:
            return ControllerKind.STIFF


def controller_kind(cls: type[ControllerInterface]) -> ControllerKind:
    """The kind ``cls`` declares; a value that is not a :class:`ControllerKind` is stiff."""
    kind = getattr(cls, "kind", ControllerKind.STIFF)
    return kind if isinstance(kind, ControllerKind) else ControllerKind.STIFF
