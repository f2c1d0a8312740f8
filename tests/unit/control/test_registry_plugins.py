"""The controller registry: built-in names, suggestions, and plugins from entry points.

The plugin tests install a real (if tiny) distribution: a ``*.dist-info`` directory with
METADATA and entry_points.txt next to a module, on a tmp path put on ``sys.path``, which is
exactly what ``importlib.metadata`` finds for a pip-installed package.
"""

from __future__ import annotations

import logging
import sys
import uuid
from pathlib import Path

import pytest

from bar.control import (
    ENTRY_POINT_GROUP,
    ControllerInterface,
    ControllerManager,
    ControllerRegistry,
    JointLimits,
    LifecycleState,
    ReturnType,
    UnknownControllerType,
)
from bar.controllers import BUILTIN_CONTROLLERS, ZeroTorqueController, default_registry
from bar.transport import Bus

BUILTIN_NAMES = [
    "bar/ZeroTorqueController",
    "bar/DampingController",
    "bar/StandbyController",
    "bar/RLPolicyController",
    "bar/RemotePolicyController",
    "bar/JointStateBroadcaster",
]

WAVE_MODULE = '''
from bar.control import ControllerInterface, ReturnType, all_command_interfaces
from bar.controllers.params import ControllerParams


class WaveParams(ControllerParams):
    amplitude: float = 0.1


class Wave(ControllerInterface):
    Params = WaveParams

    def command_interface_configuration(self):
        return all_command_interfaces(self.params.joints)

    def update(self, time, period):
        return ReturnType.OK


class NotAController:
    pass
'''


def install_plugin(
    root: Path, monkeypatch: pytest.MonkeyPatch, entry_points: dict[str, str]
) -> str:
    """Install a distribution ``acme-bar`` on ``root`` whose module defines ``Wave``.

    ``entry_points`` maps entry-point names to ``attr`` of the plugin module (or to a
    complete ``module:attr`` when it holds a colon). Returns the plugin module's name.
    """
    module = f"acme_wave_{uuid.uuid4().hex[:8]}"  # fresh per test: nothing cached
    (root / f"{module}.py").write_text(WAVE_MODULE)
    dist = root / "acme_bar-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-bar\nVersion: 0.1.0\n")
    lines = [f"[{ENTRY_POINT_GROUP}]"]
    for name, target in entry_points.items():
        value = target if ":" in target else f"{module}:{target}"
        lines.append(f"{name} = {value}")
    (dist / "entry_points.txt").write_text("\n".join(lines) + "\n")
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.delitem(sys.modules, module, raising=False)
    return module


# ---------------------------------------------------------------------------- built-ins


def test_default_registry_resolves_every_builtin_type() -> None:
    registry = default_registry()
    for name in BUILTIN_NAMES:
        assert registry.resolve(name) is BUILTIN_CONTROLLERS[name]
    assert set(BUILTIN_NAMES) <= set(registry.names())
    assert registry.names() == sorted(registry.names())


def test_unknown_type_names_the_closest_known_type_and_lists_all() -> None:
    with pytest.raises(UnknownControllerType) as info:
        default_registry().resolve("bar/DampingControler")
    err = info.value
    assert err.suggestion == "bar/DampingController"
    assert "did you mean 'bar/DampingController'?" in str(err)
    for name in BUILTIN_NAMES:
        assert name in str(err)
    assert err.type_name == "bar/DampingControler"


def test_unknown_type_far_from_everything_suggests_nothing() -> None:
    with pytest.raises(UnknownControllerType) as info:
        default_registry().resolve("zzzzzzzz")
    assert info.value.suggestion is None
    assert "did you mean" not in str(info.value)


def test_register_refuses_a_name_without_a_package() -> None:
    with pytest.raises(ValueError, match="package/ClassName"):
        ControllerRegistry().register("ZeroTorqueController", ZeroTorqueController)


def test_register_then_resolve_returns_the_class() -> None:
    registry = ControllerRegistry()
    registry.register("mine/Zero", ZeroTorqueController)
    assert registry.resolve("mine/Zero") is ZeroTorqueController


# ------------------------------------------------------------------------- plugins


def test_entry_point_plugin_resolves_by_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    module = install_plugin(tmp_path, monkeypatch, {"acme/Wave": "Wave"})
    cls = default_registry().resolve("acme/Wave")
    assert cls.__name__ == "Wave"
    assert cls.__module__ == module
    assert issubclass(cls, ControllerInterface)
    assert "acme/Wave" in default_registry().names()


def test_entry_point_plugin_is_suggested_for_a_misspelt_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    install_plugin(tmp_path, monkeypatch, {"acme/Wave": "Wave"})
    with pytest.raises(UnknownControllerType) as info:
        default_registry().resolve("acme/Wav")
    assert info.value.suggestion == "acme/Wave"


def test_a_broken_plugin_does_not_hide_the_others(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    install_plugin(
        tmp_path,
        monkeypatch,
        {"acme/Wave": "Wave", "acme/Broken": "no_such_module_anywhere_xyz:Thing"},
    )
    registry = default_registry()
    with caplog.at_level(logging.WARNING, logger="bar.control.registry"):
        assert registry.resolve("acme/Wave").__name__ == "Wave"
    assert "acme/Broken" not in registry.names()
    assert registry.resolve("bar/ZeroTorqueController") is ZeroTorqueController
    assert any("acme/Broken" in r.getMessage() for r in caplog.records)


def test_a_plugin_that_is_not_a_controller_is_ignored(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    install_plugin(tmp_path, monkeypatch, {"acme/Nope": "NotAController"})
    with caplog.at_level(logging.WARNING, logger="bar.control.registry"):
        names = default_registry().names()
    assert "acme/Nope" not in names
    assert any("not a ControllerInterface" in r.getMessage() for r in caplog.records)


def test_a_plugin_cannot_replace_a_builtin_type(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    install_plugin(tmp_path, monkeypatch, {"bar/ZeroTorqueController": "Wave"})
    assert default_registry().resolve("bar/ZeroTorqueController") is ZeroTorqueController


def test_plugin_is_loadable_by_the_controller_manager(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    install_plugin(tmp_path, monkeypatch, {"acme/Wave": "Wave"})
    cm = ControllerManager(
        [JointLimits("j0", -1, 1, 1, 1, 1, 1)], 100.0, Bus(), lambda: 0.0, default_registry()
    )
    wave = cm.load_controller("wave", "acme/Wave", {"joints": ["j0"], "amplitude": 0.5})
    assert wave.params.amplitude == 0.5  # type: ignore[attr-defined]
    assert cm.configure_controller("wave") is ReturnType.OK
    assert cm.switch_controller(activate=["wave"]).ok
    assert wave.lifecycle_state is LifecycleState.ACTIVE


def test_entry_points_are_read_once_per_registry(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    registry = default_registry()
    assert "acme/Wave" not in registry.names()
    install_plugin(tmp_path, monkeypatch, {"acme/Wave": "Wave"})
    assert "acme/Wave" not in registry.names()  # already scanned
    assert "acme/Wave" in default_registry().names()  # a new registry scans again

