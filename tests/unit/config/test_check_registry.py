"""The robot file's checks: each registered once by name, run in every load in one order."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from bar.config import check_file
from bar.config.check_registry import CheckContext, Phase, check, registered, unregister
from bar.validation import validate_path

from .helpers import SMALL_ROBOT

FILE_CHECKS = [
    "robot.joints.unique",
    "controllers.params",
    "controllers.robot",
    "controller_manager.update_rates",
    "controller_manager.fallbacks",
    "controller_manager.startup",
]
LOADED_CHECKS = [
    "mode_manager.joy",
    "mode_manager.tick_rate",
    "hardware",
    "controllers.policies",
    "policy_runner",
    "transport.subscribe",
]


def test_bars_checks_are_registered_by_name_in_the_order_they_run() -> None:
    assert [c.name for c in registered(Phase.FILE)][:len(FILE_CHECKS)] == FILE_CHECKS
    assert [c.name for c in registered(Phase.LOADED)][:len(LOADED_CHECKS)] == LOADED_CHECKS
    assert all(c.doc for c in registered()), "every check says what it checks"


def test_a_second_check_with_a_taken_name_is_refused() -> None:
    with pytest.raises(ValueError, match=r"'controllers\.robot' is already registered"):
        check("controllers.robot")(lambda ctx: None)


@pytest.fixture
def robot_file(tmp_path: Path) -> Path:
    path = tmp_path / "robot.yaml"
    path.write_text(SMALL_ROBOT)
    return path


@pytest.fixture
def no_knees() -> Iterator[None]:
    """A check from outside bar: no joint may be called knee."""

    @check("test.no_knees")
    def _no_knees(ctx: CheckContext) -> None:
        """No joint is called knee."""
        if ctx.robot is None:
            return
        for i, joint in enumerate(ctx.robot.joints):
            if joint.name == "knee":
                ctx.checker.add(("robot", "joints", i, "name"), "no knees here")

    yield
    unregister("test.no_knees")


def test_a_registered_check_runs_in_every_load_and_its_problem_is_located(
    robot_file: Path, no_knees: None,
) -> None:
    loaded, problems = check_file(robot_file)
    assert loaded is None
    [problem] = problems
    assert (problem.path, problem.message) == ("robot.joints[1].name", "no knees here")
    assert problem.location is not None and problem.location.line == 6


def test_a_loaded_check_runs_in_validate_but_not_in_a_plain_load(robot_file: Path) -> None:
    seen: list[str] = []

    @check("test.loaded_only", Phase.LOADED)
    def _loaded_only(ctx: CheckContext) -> None:
        """Records that it ran."""
        assert ctx.loaded is not None
        seen.append(ctx.loaded.robot.name)

    try:
        loaded, problems = check_file(robot_file)
        assert loaded is not None and problems == [] and seen == []
        validate_path(robot_file)
        assert seen == ["tiny"]
    finally:
        unregister("test.loaded_only")
    assert "test.loaded_only" not in [c.name for c in registered()]


def test_a_skipped_check_does_not_run_and_an_unknown_name_to_skip_is_refused(
    robot_file: Path,
) -> None:
    ran: list[str] = []

    @check("test.skippable", Phase.LOADED)
    def _skippable(ctx: CheckContext) -> None:
        """Records that it ran."""
        ran.append("ran")

    try:
        validate_path(robot_file, skip=("test.skippable",))
        assert ran == []
        validate_path(robot_file)
        assert ran == ["ran"]
        with pytest.raises(ValueError, match=r"test\.no_such"):
            validate_path(robot_file, skip=("test.no_such",))
    finally:
        unregister("test.skippable")
