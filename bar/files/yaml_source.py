"""Read YAML with ruamel.yaml and remember where every key and item came from.

The result is plain Python data (dicts, lists, str/int/float/bool/None) plus a
:class:`Positions` map from key paths to :class:`~bar.errors.Location`, so any later
check — pydantic's or ours — can say ``FILE:LINE:COLUMN: key.path: message``.

Mapping keys are names, as in a ROS 2 parameter file: a scalar key that YAML reads as a
number or a boolean (``1:``, ``true:``) becomes the text it stands for; a list or mapping
used as a key is an error. A file that cannot be parsed — bad syntax, a duplicate key, a
byte that is not UTF-8 — is a :class:`~bar.errors.ConfigError` located at the offending
line and column.

Hostile files are refused the same way: a tag other than YAML's plain ones (``!!python/…``,
``!foo``, ``!!binary``, ``!!set``) is an error at the tagged value, the data aliases expand
to is bounded (:data:`MAX_NODES`: a "billion laughs" file is an error, not a hang), and
only regular files are read — a FIFO or a device is refused after ``fstat`` on a
non-blocking open, so reading never blocks on it — up to :data:`MAX_BYTES`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import (
    CommentedMap,
    CommentedOrderedMap,
    CommentedSeq,
    CommentedSet,
    TaggedScalar,
)
from ruamel.yaml.constructor import DuplicateKeyError
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.reader import ReaderError

from bar.errors import ConfigError, Location, Problem
from bar.files.regular import read_regular_file

KeyPath = tuple[str | int, ...]

MAX_NODES = 250_000
"""Values a document may expand to (aliases included); the shipped files have ~3,000."""
MAX_BYTES = 16 * 1024 * 1024
"""The largest YAML file read."""

_DUPLICATE = re.compile(r'found duplicate key "(.*)" with value "(.*)" \(original value: "(.*)"\)')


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
    """Key path → where it was written. Unknown paths resolve to their nearest ancestor.

    Paths copied from another file with :meth:`graft` also remember how they are spelled
    there (:meth:`written`), so a problem found in a ROS 2 parameter file names the keys of
    that file, not bar's equivalent ones.
    """

    def __init__(self, file: str) -> None:
        self.file = file
        self._where: dict[KeyPath, Location] = {(): Location(file, 1, 1)}
        self._written: dict[KeyPath, KeyPath] = {}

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

    def written(self, path: KeyPath) -> KeyPath:
        """``path`` spelled as in the file it came from (itself unless grafted)."""
        for end in range(len(path), 0, -1):
            source = self._written.get(tuple(path[:end]))
            if source is not None:
                return source + tuple(path[end:])
        return tuple(path)

    def graft(self, other: Positions, source: KeyPath, target: KeyPath) -> None:
        """Copy ``other``'s positions under ``source`` so they answer for ``target``."""
        n = len(source)
        for path, location in other._where.items():
            if path[:n] == source:
                self._where[target + path[n:]] = location
        self._written[target] = other.written(source)


def _key_name(key: Any) -> str | None:
    """A mapping key as the name it stands for; None for a list or mapping used as a key."""
    if isinstance(key, str):
        return str(key)
    if key is None:
        return "null"
    if isinstance(key, bool):
        return "true" if key else "false"
    if isinstance(key, int | float):
        return str(key)
    if isinstance(key, tuple | list | dict | CommentedMap | CommentedSeq):
        return None
    return str(key)  # dates and other YAML scalars


def _key_location(node: CommentedMap, key: Any, file: str) -> Location:
    """Where ``key`` of ``node`` was written; a key merged in by ``<<:`` is found at its source."""
    try:
        line, col = node.lc.key(key)
        return Location(file, line + 1, col + 1)
    except (KeyError, TypeError):
        pass
    for merged in getattr(node, "merge", None) or []:
        # ruamel.yaml keeps the maps merged in with ``<<:`` (bare, or as (index, map))
        source = merged[1] if isinstance(merged, tuple) else merged
        if isinstance(source, CommentedMap) and key in source:
            return _key_location(source, key, file)
    return Location(file, (node.lc.line or 0) + 1, (node.lc.col or 0) + 1)


class _TooBig(Exception):
    """The document expands to more than MAX_NODES values."""


def _tag_of(node: Any) -> str | None:
    """An explicit tag that is not one of YAML's plain ones, or None."""
    if isinstance(node, TaggedScalar):
        return str(node.tag.value)
    if isinstance(node, CommentedSet | CommentedOrderedMap | bytes):
        return {CommentedSet: "!!set", CommentedOrderedMap: "!!omap"}.get(type(node), "!!binary")
    tag = getattr(node, "tag", None)
    value = getattr(tag, "value", None)
    if isinstance(node, CommentedMap | CommentedSeq) and value:
        return str(value)
    return None


def _plain(node: Any, path: KeyPath, positions: Positions, problems: list[Problem],
           budget: list[int] | None = None) -> Any:
    if budget is None:
        budget = [MAX_NODES]
    budget[0] -= 1
    if budget[0] < 0:
        raise _TooBig
    tag = _tag_of(node)
    if tag is not None:
        tag = tag.replace("tag:yaml.org,2002:", "!!")
        problems.append(Problem(positions.lookup(path), format_path(path),
                                f"the tag {tag} is not allowed: bar reads plain YAML values "
                                "only"))
        return None
    if isinstance(node, CommentedMap):
        out: dict[Any, Any] = {}
        for key, value in node.items():
            where = _key_location(node, key, positions.file)
            name = _key_name(key)
            if name is None:
                problems.append(
                    Problem(where, format_path(path), "a key must be a name, not a list or mapping")
                )
                continue
            if name in out:  # ``1:`` and ``"1":`` name the same key
                problems.append(
                    Problem(where, format_path((*path, name)), f"duplicate key {name!r}")
                )
                continue
            positions.set((*path, name), where)
            out[name] = _plain(value, (*path, name), positions, problems, budget)
        return out
    if isinstance(node, CommentedSeq):
        items: list[Any] = []
        for i, value in enumerate(node):
            line, col = node.lc.item(i)
            positions.set((*path, i), Location(positions.file, line + 1, col + 1))
            items.append(_plain(value, (*path, i), positions, problems, budget))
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


def _map_path(node: Any, line: int, col: int, path: KeyPath = ()) -> KeyPath | None:
    """The key path of the mapping that starts at 0-based ``line``/``col``, if any."""
    if isinstance(node, CommentedMap):
        if (node.lc.line, node.lc.col) == (line, col):
            return path
        items: Iterable[tuple[Any, Any]] = node.items()
    elif isinstance(node, CommentedSeq):
        items = enumerate(node)
    else:
        return None
    for key, value in items:
        name = key if isinstance(key, int) and isinstance(node, CommentedSeq) else _key_name(key)
        if name is None:
            continue
        found = _map_path(value, line, col, (*path, name))
        if found is not None:
            return found
    return None


def _duplicate_key_problem(exc: DuplicateKeyError, text: str, file: str) -> Problem:
    """'key "x" is given twice', at the second one, naming the key path when it can."""
    mark = exc.problem_mark
    where = Location(file, mark.line + 1, mark.column + 1) if mark else Location(file, 1, 1)
    found = _DUPLICATE.search(str(exc.problem or ""))
    if not found:
        return Problem(where, "", f"not valid YAML: {exc.problem}")
    key, value, first = found.groups()
    path = ""
    if exc.context_mark is not None:
        yaml = YAML(typ="rt")
        yaml.allow_duplicate_keys = True
        try:
            document = yaml.load(text)
            parent = _map_path(document, exc.context_mark.line, exc.context_mark.column)
        except Exception:  # the path is a courtesy; the message stands without it
            parent = None
        if parent is not None:
            path = format_path((*parent, key))
    return Problem(
        where, path, f"duplicate key {key!r}: given again as {value}, already set to {first}"
    )


def _marked_problem(exc: MarkedYAMLError, file: str) -> Problem:
    mark = exc.problem_mark or exc.context_mark
    where = Location(file, mark.line + 1, mark.column + 1) if mark else Location(file, 1, 1)
    what = str(exc.problem or exc)
    context = exc.context
    if context and what.startswith("but "):  # "expected a single document, but found another"
        what = f"{context}, {what}"
    elif context and exc.context_mark is not None and exc.context_mark is not mark:
        what += f" ({context} that starts at line {exc.context_mark.line + 1})"
    elif context:
        what += f" ({context})"
    what = what.replace("'<stream end>'", "the end of the file")
    if "'\\t'" in what:
        what += "; indent with spaces, not tabs"
    return Problem(where, "", f"not valid YAML: {what}")


def _offset_location(text: str, offset: int, file: str) -> Location:
    before = text[:offset]
    line = before.count("\n") + 1
    return Location(file, line, offset - (before.rfind("\n") + 1) + 1)


MAX_FLOW_DEPTH = 100
"""Deepest nesting of ``[ ]`` and ``{ }`` read. ruamel's scanner does work per open level for
every token, so a few thousand levels take it tens of seconds before Python's recursion
limit ends the parse; such a file is refused at once instead."""


def _flow_depth_problem(text: str, file: str) -> Problem | None:
    """Where ``text`` nests flow collections deeper than :data:`MAX_FLOW_DEPTH`, or None.

    Brackets in comments and quoted scalars do not count (a quote opens a scalar only where
    a scalar can start, so the apostrophe of ``don't`` opens nothing).
    """
    if text.count("[") + text.count("{") <= MAX_FLOW_DEPTH:
        return None  # cannot nest deeper than it has brackets: the usual case, no scan
    depth, quote, escaped, comment, prev = 0, "", False, False, "\n"
    for offset, char in enumerate(text):
        if comment:
            comment = char != "\n"
        elif quote:
            if escaped:
                escaped = False
            elif char == "\\" and quote == '"':
                escaped = True
            elif char == quote:
                quote = ""
        elif char in "'\"" and prev in " \t\n[{,:-":
            quote = char
        elif char == "#" and prev in " \t\n":
            comment = True
        elif char in "[{":
            depth += 1
            if depth > MAX_FLOW_DEPTH:
                return Problem(_offset_location(text, offset, file), "",
                               f"not readable: nested too deeply (more than "
                               f"{MAX_FLOW_DEPTH} levels of [ ] or {{ }})")
        elif char in "]}":
            depth = max(0, depth - 1)
        prev = char
    return None


def parse_yaml(text: str, file: str) -> tuple[Any, Positions]:
    """Parse ``text``; raise :class:`ConfigError` (with line and column) if it is not YAML."""
    if (too_deep := _flow_depth_problem(text, file)) is not None:
        raise ConfigError([too_deep])
    yaml = YAML(typ="rt")
    yaml.allow_duplicate_keys = False
    positions = Positions(file)
    try:
        document = yaml.load(text)
    except DuplicateKeyError as exc:
        raise ConfigError([_duplicate_key_problem(exc, text, file)]) from None
    except MarkedYAMLError as exc:
        raise ConfigError([_marked_problem(exc, file)]) from None
    except ReaderError as exc:
        where = _offset_location(text, exc.position, file)
        char = exc.character
        code = ord(char) if isinstance(char, str) else int(char)
        raise ConfigError(
            [
                Problem(
                    where,
                    "",
                    f"not valid YAML: character #x{code:04x} is not allowed in YAML text "
                    "(is this a binary file?)",
                )
            ]
        ) from None
    except YAMLError as exc:
        raise ConfigError([Problem(Location(file, 1, 1), "", f"not valid YAML: {exc}")]) from None
    except RecursionError:
        raise ConfigError(
            [Problem(Location(file, 1, 1), "", "not readable: nested too deeply")]
        ) from None
    except ValueError as exc:  # e.g. an integer with thousands of digits
        reason = str(exc).split(";")[0] or type(exc).__name__
        raise ConfigError(
            [Problem(Location(file, 1, 1), "", f"a value cannot be read: {reason}")]
        ) from None
    problems: list[Problem] = []
    try:
        data = _plain(document, (), positions, problems)
    except RecursionError:
        problems.append(Problem(Location(file, 1, 1), "", "not readable: nested too deeply"))
    except _TooBig:
        problems = [Problem(Location(file, 1, 1), "", f"not readable: the document expands to "
                            f"more than {MAX_NODES:,} values (aliases of aliases?)")]
    if problems:
        raise ConfigError(problems)
    return data, positions


def load_yaml(path: str | Path, name: str | None = None) -> tuple[Any, Positions]:
    """Read and parse a YAML file; an unreadable file is a :class:`ConfigError` too.

    ``name`` is how messages name the file (default: ``path`` as given). A file that cannot
    be opened gives a problem without a location; a file that is not UTF-8 text (a binary
    file, say) gives one at the first byte that cannot be decoded.
    """
    path = Path(path)
    name = name or str(path)
    try:
        raw = read_regular_file(path, MAX_BYTES)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigError([Problem(None, "", f"cannot read {name}: {reason}")]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        good = raw[: exc.start].decode("utf-8", errors="replace")
        where = _offset_location(good, len(good), name)
        raise ConfigError(
            [
                Problem(
                    where,
                    "",
                    f"not UTF-8 text: byte 0x{raw[exc.start]:02x} cannot be decoded (a YAML "
                    "file must be UTF-8 text; is this a binary file, or saved in another "
                    "encoding?)",
                )
            ]
        ) from None
    return parse_yaml(text, name)
