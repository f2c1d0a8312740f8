"""Turn pydantic's ValidationError into :class:`~bar.errors.Problem` s a robot engineer reads.

Each error gets the YAML location of its key, the key path as written in the file, and a
message that says what was expected and what was found; an unknown key names the closest
known one.
"""

from __future__ import annotations

import difflib
import typing
from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, ValidationError

from bar.config.yaml_source import KeyPath, Positions, format_path
from bar.errors import Problem


def _walk_data(data: Any, loc: KeyPath) -> KeyPath:
    """``loc`` with pydantic's union tags removed, so it names keys that are in the file."""
    out: list[str | int] = []
    node = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(node, dict) and part in node:
            node = node[part]
            out.append(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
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
            args = typing.get_args(tp)
            tp = args[-1] if args else None
        else:
            return None
    while typing.get_origin(tp) in (typing.Union, typing.Annotated) or (
        type(tp).__name__ == "UnionType"
    ):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        tp = args[0] if args else None
    return tp if isinstance(tp, type) and issubclass(tp, BaseModel) else None


def _message(err: Any, model: type[BaseModel] | None, path: KeyPath) -> str:
    kind = err["type"]
    if kind == "missing":
        return "required, but missing"
    if kind == "extra_forbidden":
        key = str(path[-1]) if path else "?"
        parent = _model_at(model, path[:-1]) if model else None
        hint = ""
        if parent is not None:
            close = difflib.get_close_matches(key, list(parent.model_fields), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f"; known: {list(parent.model_fields)}"
        return f"unknown key {key!r}{hint}"
    msg = str(err["msg"])
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    given = err.get("input")
    if isinstance(given, (int, float, str, bool)) or given is None:
        msg += f" (got {given!r})"
    return msg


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
        full = prefix + loc
        problems.append(
            Problem(positions.lookup(full), format_path(full), _message(err, model, loc))
        )
    return problems
