"""Keys carry the robot's name: the namespace of a robot file's transport section."""

from __future__ import annotations

from pathlib import Path

from bar.cli.mode import transport_of
from bar.transport.spec import TransportSpec, namespace_of
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]


def test_the_namespace_defaults_to_the_robots_name() -> None:
    report = validate_path(ROOT / "configs/bar_lite.yaml")
    assert report.loaded is not None, report.problems
    spec = report.loaded.config.transport
    assert spec.namespace == "bar_lite"
    assert spec.key_space() == "bar/bar_lite"


def test_bar_mode_reads_the_same_key_space_from_the_file() -> None:
    assert transport_of(str(ROOT / "configs/bar_lite.yaml")).key_space() == "bar/bar_lite"


def test_an_empty_namespace_gives_the_plain_prefix() -> None:
    assert TransportSpec(namespace="").key_space() == "bar"
    assert TransportSpec(namespace="left", key_prefix="lab").key_space() == "lab/left"


def test_characters_zenoh_reserves_are_replaced() -> None:
    assert namespace_of("bar-lite 2") == "bar-lite_2"
    assert namespace_of("a/b*c$d#e?f") == "a_b_c_d_e_f"
    assert namespace_of("") == "_"
