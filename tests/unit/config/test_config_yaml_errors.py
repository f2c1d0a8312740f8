"""A file that is not good YAML gives one located problem, never an exception."""

from __future__ import annotations

from bar.config import check_file, parse_yaml
from bar.errors import ConfigError

from .helpers import SMALL_ROBOT, edit, line_of, only_problem, problems_in


def test_syntax_error_names_file_line_and_column(write, bar_lite_text):
    text = edit(bar_lite_text, "  update_rate: 500", "  update_rate: [500")
    path = write(text)
    problem = only_problem(path)
    # the unclosed '[' is found when the next key's ':' turns up
    assert problem.location.file == str(path)
    assert problem.location.line == line_of(text, "update_rate: [500") + 1
    assert problem.location.column == len("  controllers:")
    assert problem.message.startswith("not valid YAML: expected ',' or ']'")
    assert f"starts at line {line_of(text, 'update_rate: [500')}" in problem.message
    assert str(problem).startswith(f"{path}:{problem.location.line}:{problem.location.column}: ")


def test_mapping_value_in_the_wrong_place_is_a_syntax_error_at_its_line(write):
    path = write(SMALL_ROBOT.replace("  name: tiny\n", "  name: tiny: robot\n"))
    problem = only_problem(path)
    assert (problem.location.line, problem.location.column) == (2, 13)
    assert "mapping values are not allowed here" in problem.message


def test_duplicate_key_points_at_the_second_one_and_names_the_key_path(write, bar_lite_text):
    text = edit(bar_lite_text, "  update_rate: 500\n", "  update_rate: 500\n  update_rate: 400\n")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "update_rate: 400")
    assert problem.location.column == 3
    assert problem.path == "controller_manager.update_rate"
    assert problem.message == "duplicate key 'update_rate': given again as 400, already set to 500"


def test_duplicate_key_inside_a_flow_mapping_names_its_path(write):
    text = SMALL_ROBOT.replace("velocity_limit: 10, effort_limit: 20}\n    - {name: knee",
                               "velocity_limit: 10, velocity_limit: 5, effort_limit: 20}\n"
                               "    - {name: knee")
    problem = only_problem(write(text))
    assert problem.location.line == 5
    assert problem.path == "robot.joints[0].velocity_limit"
    assert "duplicate key 'velocity_limit'" in problem.message


def test_tab_indentation_says_to_indent_with_spaces(write):
    problem = only_problem(write(SMALL_ROBOT.replace("  name: tiny", "\tname: tiny")))
    assert problem.location.line == 2
    assert problem.message.endswith("indent with spaces, not tabs")


def test_second_document_is_refused(write):
    problem = only_problem(write(SMALL_ROBOT + "---\nrobot: {}\n"))
    assert problem.location.line == 13
    assert "expected a single document" in problem.message


def test_empty_file_says_it_is_empty_and_what_a_robot_file_holds(write):
    problem = only_problem(write(""))
    assert (problem.location.line, problem.location.column) == (1, 1)
    assert problem.message.startswith("the file is empty; a robot file is a mapping with robot:")


def test_comment_only_file_counts_as_empty(write):
    assert only_problem(write("# nothing here\n")).message.startswith("the file is empty")


def test_yaml_list_instead_of_mapping_is_refused(write):
    problem = only_problem(write("- robot\n- controller_manager\n"))
    assert problem.message.startswith("the file holds a list; a robot file is a mapping")


def test_single_scalar_is_refused(write):
    assert only_problem(write("bar_lite\n")).message.startswith(
        "the file holds a single value ('bar_lite')"
    )


def test_binary_file_is_reported_at_the_first_byte_that_is_not_utf8(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_bytes(b"robot:\n  name: \x89PNG\r\n\x1a\n\x00\x00")
    problem = only_problem(path)
    assert (problem.location.line, problem.location.column) == (2, 9)
    assert problem.message.startswith("not UTF-8 text: byte 0x89 cannot be decoded")


def test_nul_byte_in_utf8_text_is_located(write):
    problem = only_problem(write("robot:\n  name: a\x00b\n"))
    assert (problem.location.line, problem.location.column) == (2, 10)
    assert "character #x0000 is not allowed" in problem.message


def test_file_that_cannot_be_opened_is_a_problem_without_a_location(tmp_path):
    _, problems = check_file(tmp_path / "missing.yaml")
    assert [(p.location, p.message) for p in problems] == [
        (None, f"cannot read {tmp_path / 'missing.yaml'}: No such file or directory")
    ]


def test_directory_is_a_problem_not_an_exception(tmp_path):
    _, problems = check_file(tmp_path)
    assert len(problems) == 1
    assert problems[0].message == f"cannot read {tmp_path}: Is a directory"


def test_integer_with_thousands_of_digits_is_a_problem_not_an_exception(write):
    problem = only_problem(write(SMALL_ROBOT.replace("velocity_limit: 10,", "velocity_limit: "
                                                     + "9" * 5000 + ",", 1)))
    assert problem.message.startswith("a value cannot be read")


def test_absurdly_deep_nesting_is_refused_where_it_gets_too_deep(write):
    # Refused before the YAML parser sees it: ruamel takes tens of seconds on 3,000 levels.
    problem = only_problem(write("robot: " + "[" * 3000 + "]" * 3000 + "\n"))
    assert problem.message == "not readable: nested too deeply (more than 100 levels of [ ] or { })"
    assert (problem.location.line, problem.location.column) == (1, 8 + 100)


def test_brackets_in_quotes_and_comments_do_not_count_as_nesting(write):
    deep = "[" * 150
    text = (SMALL_ROBOT + f"# {deep}\n"
            + f"extra_quoted: '{deep}'\nextra_double: \"\\\" {deep}\"\n"
            + "extra_apostrophe: don't\n")
    problems = problems_in(write(text))  # read whole: only its three extra keys are wrong
    assert sorted(p.path for p in problems) == ["extra_apostrophe", "extra_double",
                                                "extra_quoted"]
    assert all(p.message.startswith("unknown key") for p in problems)


def test_nesting_up_to_the_limit_is_read(write):
    problems = problems_in(write("robot: " + "[" * 100 + "]" * 100 + "\n"))
    # read, so the schema speaks: robot is a list, not the mapping it should be
    assert any(p.path == "robot" and p.message.startswith("expected a mapping")
               for p in problems), problems
    assert not any("nested too deeply" in p.message for p in problems)


def test_numeric_key_is_read_as_the_name_it_stands_for(write):
    problem = only_problem(write(SMALL_ROBOT + "2: two\n"))
    assert (problem.location.line, problem.path) == (13, "2")
    assert problem.message.startswith("unknown key '2'")


def test_list_used_as_a_key_is_refused_at_its_line(write):
    problem = only_problem(write(SMALL_ROBOT + "? [a, b]\n: 1\n"))
    assert problem.location.line == 13
    assert problem.message == "a key must be a name, not a list or mapping"


def test_anchors_aliases_and_merge_keys_are_read(write):
    text = SMALL_ROBOT.replace("        joints: [hip, knee]\n", "        joints: &j [hip, knee]\n")
    text += (
        "    damping_controller:\n"
        "      type: bar/DampingController\n"
        "      params: &damping\n"
        "        joints: *j\n"
        "        damping: [1.0, 1.0]\n"
        "    soft_controller:\n"
        "      type: bar/DampingController\n"
        "      params:\n"
        "        <<: *damping\n"
        "        damping_scalar: 2.0\n"
    )
    assert problems_in(write(text)) == []


def test_error_in_a_merged_key_points_at_where_it_is_written(write):
    text = SMALL_ROBOT + (
        "    damping_controller:\n"
        "      type: bar/DampingController\n"
        "      params: &damping\n"
        "        joints: [hip, knee]\n"
        "        damping: [1.0, fast]\n"
        "    soft_controller:\n"
        "      type: bar/DampingController\n"
        "      params:\n"
        "        <<: *damping\n"
        "        damping_scalar: 2.0\n"
    )
    problems = problems_in(write(text))
    assert [(p.location.line, p.path) for p in problems] == [
        (17, "controller_manager.controllers.damping_controller.params.damping[1]"),
        (17, "controller_manager.controllers.soft_controller.params.damping[1]"),
    ]


def test_parse_yaml_raises_config_error_with_every_located_problem():
    try:
        parse_yaml("a: [1\n", "inline.yaml")
    except ConfigError as exc:
        assert [str(p.location) for p in exc.problems] == ["inline.yaml:2:1"]
    else:
        raise AssertionError("parse_yaml accepted broken YAML")


def test_number_key_and_text_key_for_the_same_name_are_a_duplicate(write):
    problem = only_problem(write(SMALL_ROBOT + "7: a\n'7': b\n"))
    assert (problem.location.line, problem.path, problem.message) == (14, "7", "duplicate key '7'")


def _parse_problems(text: str) -> list[str]:
    try:
        parse_yaml(text, "f.yaml")
    except ConfigError as exc:
        return [str(p) for p in exc.problems]
    raise AssertionError("parsed without a problem")


def test_python_and_unknown_tags_are_refused_at_the_tagged_value():
    found = _parse_problems('a: 1\nb: !!python/object/apply:os.system ["echo hi"]\n'
                            "c: !local 3\nd: !!binary aGk=\n")
    assert found[0] == ("f.yaml:2:1: b: the tag !!python/object/apply:os.system is not "
                        "allowed: bar reads plain YAML values only")
    assert found[1].startswith("f.yaml:3:1: c: the tag !local is not allowed")
    assert found[2].startswith("f.yaml:4:1: d: the tag !!binary is not allowed")


def test_alias_expansion_is_bounded_billion_laughs():
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):  # 10**9 values if expanded
        levels.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    found = _parse_problems("\n".join(levels) + "\n")
    assert found == ["f.yaml:1:1: not readable: the document expands to more than 250,000 "
                     "values (aliases of aliases?)"]


def test_a_few_aliases_still_work():
    data, _ = parse_yaml("a: &g [1, 2]\nb: *g\n", "f.yaml")
    assert data == {"a": [1, 2], "b": [1, 2]}


def test_a_fifo_or_a_device_is_refused_without_blocking(tmp_path):
    import os

    fifo = tmp_path / "robot.yaml"
    os.mkfifo(fifo)  # nobody ever writes: opening it for reading would block forever
    for path, kind in ((fifo, "a FIFO (named pipe)"), ("/dev/zero", "a device")):
        _loaded, problems = check_file(path)
        assert [p.message for p in problems] == [
            f"cannot read {path}: {kind}, not a regular file"]


def test_an_empty_or_comment_only_file_is_a_located_error(write):
    for text in ("", "# nothing but a comment\n\n"):
        problem = only_problem(write(text))
        assert problem.location is not None and problem.location.line == 1
        assert "the file is empty" in problem.message


def test_an_empty_chart_file_is_a_located_error():
    from bar.modes.spec import parse_chart

    for text in ("", "# a chart, one day\n"):
        try:
            parse_chart(text, "chart.yaml")
        except ConfigError as exc:
            assert [str(p) for p in exc.problems] == [
                "chart.yaml:1:1: expected a mapping (key: value), got nothing (an empty value)"]
        else:
            raise AssertionError("an empty chart was accepted")
