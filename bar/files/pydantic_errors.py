"""Turn pydantic's ValidationError into :class:`~bar.errors.Problem` s a robot engineer reads.

Each error gets the YAML location of its key, the key path as written in the file, and a
message that says what was expected and what was found; an unknown key names the closest
known one.
"""

from __future__ import annotations

import typing
from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, ValidationError

from bar.errors import Problem
from bar.files.yaml_source import KeyPath, Positions, format_path
from bar.suggest import did_you_mean


def _walk_data(data: Any, loc: KeyPath) -> KeyPath:
    """``loc`` with pydantic's union tags removed, so it names keys that are in the file."""
    out: list[str | int] = []
    node = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        in_dict = isinstance(node, dict) and part in node
        in_list = isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        if in_dict or in_list:
            node = node[part]  # type: ignore[index]
            out.append(part)
        elif last or not isinstance(node, dict | list):
            out.append(part)
            node = None
        # else: a tag pydantic inserted (discriminated unions, function validators): skip
    return tuple(out)


def _model_at(model: type[BaseModel] | None, path: KeyPath) -> type[BaseModel] | None:
    """The pydantic model that validates the mapping at ``path`` (best effort)."""
    tp: Any = model
    for part in path:
        while typing.get_origin(tp) in (typing.Union, typing.Annotated) or (
            type(tp).__name__ == "UnionType"
        ):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            tp = args[0] if args else None
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            field = tp.model_fields.get(str(part))
            tp = field.annotation if field else None
        elif typing.get_origin(tp) in (dict, list, tuple):
            inner = typing.get_args(tp)
            tp = inner[-1] if inner else None
        else:
            return None
    while typing.get_origin(tp) in (typing.Union, typing.Annotated) or (
        type(tp).__name__ == "UnionType"
    ):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        tp = args[0] if args else None
    return tp if isinstance(tp, type) and issubclass(tp, BaseModel) else None


_EXPECTED = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "a whole number",
    "int_parsing": "a whole number",
    "int_from_float": "a whole number",
    "string_type": "text",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "list_type": "a list",
    "tuple_type": "a list",
    "dict_type": "a mapping (key: value)",
    "model_type": "a mapping (key: value)",
    "model_attributes_type": "a mapping (key: value)",
}


def describe(value: Any) -> str:
    """A value as a robot engineer wrote it in YAML: ``'fast'``, ``.nan``, ``a list of 3``."""
    if value is None:
        return "nothing (an empty value)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if value != value:
            return ".nan"
        if value in (float("inf"), float("-inf")):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    if isinstance(value, int | str):
        return repr(value)
    if isinstance(value, list | tuple):
        return f"a list of {len(value)} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, dict):
        return "a mapping"
    return str(value)


def known_keys(model: type[BaseModel]) -> list[str]:
    """The keys a user may write for ``model``, as written in the file.

    A field hidden from the file (``exclude=True``) that the model's ``source_path`` maps to
    a family of keys is shown as that family (``pose_segments`` → ``pose_segment_<i>``);
    other hidden fields are not shown.
    """
    remap = getattr(model, "source_path", None)
    out: list[str] = []
    for name, info in model.model_fields.items():
        if not info.exclude:
            out.append(name)
            continue
        if remap is not None:
            written = remap((name, "<i>"))
            if written and written[0] != name:
                out.append(str(written[0]))
    return out


def _items(n: Any) -> str:
    return f"{n} item" if n == 1 else f"{n} items"


def _bound(err: Any) -> str:
    ctx = err.get("ctx") or {}
    for key, words in (
        ("gt", "greater than"),
        ("ge", "at least"),
        ("lt", "less than"),
        ("le", "at most"),
    ):
        if key in ctx:
            bound = ctx[key]
            if isinstance(bound, float) and bound.is_integer():
                bound = int(bound)  # "greater than 0", as the file would say it
            return f"must be {words} {bound}, got {describe(err.get('input'))}"
    return str(err["msg"])


def _message(err: Any, model: type[BaseModel] | None, path: KeyPath) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    given = err.get("input")
    if kind == "missing":
        if path and isinstance(path[-1], int):
            return f"missing: the list needs at least {path[-1] + 1} values"
        return "required, but missing"
    if kind == "extra_forbidden":
        key = str(path[-1]) if path else "?"
        parent = _model_at(model, path[:-1]) if model else None
        hint = ""
        if parent is not None:
            known = known_keys(parent)
            hint = did_you_mean(key, known) or f"; known: {known}"
        return f"unknown key {key!r}{hint}"
    if kind in _EXPECTED:
        return f"expected {_EXPECTED[kind]}, got {describe(given)}"
    if kind == "finite_number":
        return f"must be a finite number, got {describe(given)}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return _bound(err)
    if kind in ("too_short", "too_long"):
        actual = ctx.get("actual_length")
        if kind == "too_short":
            return f"needs at least {_items(ctx.get('min_length'))}, got {actual}"
        return f"takes at most {_items(ctx.get('max_length'))}, got {actual}"
    if kind == "string_too_short":
        return "must not be empty"
    if kind == "literal_error":
        return f"must be {ctx.get('expected')}, got {describe(given)}"
    if kind == "union_tag_invalid":
        return f"unknown type {ctx.get('tag')!r}; known: {ctx.get('expected_tags')}"
    if kind == "union_tag_not_found":
        return "required, but missing"
    msg = str(err["msg"])
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if isinstance(given, (int, float, str, bool)) or given is None:
        msg += f" (got {describe(given)})"
    return msg


def _tag_key(err: Any) -> str | None:
    """The key that chooses a union member (``type`` of ``hardware``), for tag errors."""
    if err["type"] not in ("union_tag_invalid", "union_tag_not_found"):
        return None
    key = str((err.get("ctx") or {}).get("discriminator", "")).strip("'\"")
    return key or None


def validation_problems(
    exc: ValidationError,
    data: Any,
    positions: Positions,
    prefix: KeyPath = (),
    model: type[BaseModel] | None = None,
    remap: Callable[[KeyPath], KeyPath] | None = None,
) -> list[Problem]:
    """One :class:`Problem` per pydantic error; ``prefix`` is where ``data`` sits in the file."""
    problems = []
    for err in exc.errors():
        loc: KeyPath = tuple(err["loc"])
        if remap:
            loc = remap(loc)
        loc = _walk_data(data, loc)
        message = _message(err, model, loc)
        tag = _tag_key(err)
        if tag is not None:
            loc = (*loc, tag)
        full = prefix + loc
        problems.append(
            Problem(positions.lookup(full), format_path(positions.written(full)), message)
        )
    return problems
