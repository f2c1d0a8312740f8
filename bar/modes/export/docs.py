"""Keep the diagram embedded in ``docs/statechart.md`` (and ``docs/statechart.svg``) fresh."""

from __future__ import annotations

import argparse
import re
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

from bar.errors import BarError
from bar.modes.export.common import DOCS_BEGIN, DOCS_END, REGENERATE, DiagramError
from bar.modes.export.dot import to_svg
from bar.modes.export.mermaid import to_mermaid
from bar.modes.spec import load_chart


def repo_root() -> Path:
    """The source tree this module lives in (``bar/modes/export/docs.py`` → its root)."""
    return Path(__file__).resolve().parents[3]


def docs_block(mermaid: str) -> str:
    """The Markdown put between the diagram markers of docs/statechart.md."""
    return f"{DOCS_BEGIN}\n```mermaid\n{mermaid.rstrip()}\n```\n{DOCS_END}"


def embedded_mermaid(markdown: str) -> str | None:
    """The Mermaid text between the diagram markers of ``markdown``, or None."""
    m = re.search(
        re.escape(DOCS_BEGIN) + r"\s*```mermaid\n(.*?)```\s*" + re.escape(DOCS_END),
        markdown, re.S,
    )
    return m.group(1) if m else None


def _iter_outputs(root: Path) -> Iterator[tuple[Path, str]]:
    chart = load_chart(root / "statecharts" / "mode_manager.yaml")
    md = root / "docs" / "statechart.md"
    text = md.read_text(encoding="utf-8")
    if DOCS_BEGIN not in text or DOCS_END not in text:
        raise DiagramError(f"{md}: the markers {DOCS_BEGIN} and {DOCS_END} are missing")
    start = text.index(DOCS_BEGIN)
    end = text.index(DOCS_END, start) + len(DOCS_END)
    yield md, text[:start] + docs_block(to_mermaid(chart)) + text[end:]
    if shutil.which("dot") is not None:
        yield root / "docs" / "statechart.svg", to_svg(chart)


def update_docs(root: Path | None = None, *, check: bool = False) -> list[Path]:
    """Regenerate docs/statechart.md's diagram (and docs/statechart.svg if ``dot`` exists).

    Returns the files that changed (with ``check``, that would change; nothing is written).
    The SVG is not compared in ``check`` mode: its bytes depend on the Graphviz version.
    """
    root = root or repo_root()
    changed = []
    for path, content in _iter_outputs(root):
        old = path.read_text(encoding="utf-8") if path.exists() else None
        if check:
            if path.suffix == ".md" and old != content:
                changed.append(path)
            continue
        if old != content:
            path.write_text(content, encoding="utf-8")
            changed.append(path)
    return changed


def main(argv: list[str] | None = None) -> int:
    """``python -m bar.modes.export --update-docs | --check``."""
    parser = argparse.ArgumentParser(
        prog="python -m bar.modes.export",
        description="Regenerate the statechart diagram in docs/statechart.md.",
    )
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--update-docs", action="store_true", help="rewrite the docs diagram")
    group.add_argument("--check", action="store_true", help="exit 1 if the docs are stale")
    args = parser.parse_args(argv)
    try:
        changed = update_docs(check=args.check)
    except (BarError, OSError) as exc:
        print(f"bar.modes.export: error: {exc}", file=sys.stderr)
        return 1
    if args.check:
        for path in changed:
            print(f"{path} is stale; regenerate it with: {REGENERATE}")
        return 1 if changed else 0
    for path in changed:
        print(f"wrote {path}")
    if shutil.which("dot") is None:
        print("Graphviz's dot is not installed: docs/statechart.svg was not regenerated")
    return 0
