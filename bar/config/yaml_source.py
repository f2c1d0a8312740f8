"""Read YAML with ruamel.yaml and remember where every key and item came from.

The result is plain Python data (dicts, lists, str/int/float/bool/None) plus a
:class:`Positions` map from key paths to :class:`~bar.errors.Location`, so any later
check — pydantic's or ours — can say ``FILE:LINE:COLUMN: key.path: message``.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from bar.errors import ConfigError, Location, Problem

KeyPath = tuple[str | int, ...]


def format_path(path: Iterable[str | int]) -> str:
    """``("a", "b", 3, "c")`` → ``a.b[3].c``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


class Positions:
    """Key path → where it was written. Unknown paths resolve to their nearest ancestor."""

    def __init__(self, file: str) -> None:
        self.file = file
        self._where: dict[KeyPath, Location] = {(): Location(file, 1, 1)}

    def set(self, path: KeyPath, location: Location) -> None:
        """Record where ``path`` was written."""
        self._where[path] = location

    def lookup(self, path: KeyPath) -> Location:
        """The location of ``path``, or of its closest recorded ancestor."""
        for end in range(len(path), -1, -1):
            found = self._where.get(tuple(path[:end]))
            if found is not None:
                return found
        return Location(self.file, 1, 1)

    def graft(self, other: Positions, source: KeyPath, target: KeyPath) -> None:
        """Copy ``other``'s positions under ``source`` so they answer for ``target``."""
        n = len(source)
        for path, location in other._where.items():
            if path[:n] == source:
                self._where[target + path[n:]] = location


def _plain(node: Any, path: KeyPath, positions: Positions) -> Any:
    if isinstance(node, CommentedMap):
        out: dict[Any, Any] = {}
        for key, value in node.items():
            line, col = node.lc.key(key)
            positions.set((*path, key), Location(positions.file, line + 1, col + 1))
            out[key] = _plain(value, (*path, key), positions)
        return out
    if isinstance(node, CommentedSeq):
        items: list[Any] = []
        for i, value in enumerate(node):
            line, col = node.lc.item(i)
            positions.set((*path, i), Location(positions.file, line + 1, col + 1))
            items.append(_plain(value, (*path, i), positions))
        return items
    if isinstance(node, bool) or node is None:
        return node
    if isinstance(node, int):
        return int(node)
    if isinstance(node, float):
        return float(node)
    if isinstance(node, str):
        return str(node)
    return node


def parse_yaml(text: str, file: str) -> tuple[Any, Positions]:
    """Parse ``text``; raise :class:`ConfigError` (with line and column) if it is not YAML."""
    yaml = YAML(typ="rt")
    yaml.allow_duplicate_keys = False
    positions = Positions(file)
    try:
        document = yaml.load(text)
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = Location(file, mark.line + 1, mark.column + 1) if mark else None
        what = " ".join(p for p in (exc.context, exc.problem) if p) or str(exc)
        raise ConfigError([Problem(where, "", f"not valid YAML: {what}")]) from None
    except YAMLError as exc:
        raise ConfigError([Problem(Location(file, 1, 1), "", f"not valid YAML: {exc}")]) from None
    return _plain(document, (), positions), positions


def load_yaml(path: str | Path) -> tuple[Any, Positions]:
    """Read and parse a YAML file; an unreadable file is a :class:`ConfigError` too."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError([Problem(None, "", f"cannot read {path}: {exc}")]) from None
    return parse_yaml(text, str(path))
