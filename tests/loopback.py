"""Free loopback ports for tests, and shipped robot files moved onto one.

Every shipped robot listens on Zenoh's default port of bar (``tcp/127.0.0.1:7448``, or no
``transport`` section, which means the same). A test that runs one as shipped collides with
anything else on the machine holding that port — another test run, a developer's ``bar run``
— so tests never use it: they take a port the kernel hands out (bind port 0, read it back)
and run a copy of the robot file that listens there.

``tests/`` is on ``sys.path`` (pyproject's ``[tool.pytest.ini_options] pythonpath``), so any
test imports this module as ``loopback``.
"""

from __future__ import annotations

import re
import socket
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"

_LISTEN = re.compile(r"^(\s*)listen:\s*\[[^\]]*\]", re.MULTILINE)


def free_port() -> int:
    """A TCP port nobody on loopback listens on right now (the kernel's pick for port 0)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def free_tcp_endpoint() -> str:
    """A Zenoh endpoint on a free loopback port, e.g. ``tcp/127.0.0.1:40123``."""
    return f"tcp/127.0.0.1:{free_port()}"


def on_free_port(config: Path, tmp_path: Path, endpoint: str | None = None,
                 name: str | None = None) -> Path:
    """A copy of the robot file ``config`` whose stack listens on ``endpoint`` (default: free).

    The copy lives in ``tmp_path/configs/`` next to symlinks to the shipped ``configs/*``
    folders and ``statecharts/``, so every relative path in it (model, policies, songs, the
    default statechart ``../statecharts/...``) resolves to the same files as the original's.
    A file with no ``transport`` section gets one.
    """
    endpoint = endpoint or free_tcp_endpoint()
    here = tmp_path / "configs"
    here.mkdir(parents=True, exist_ok=True)
    for source in config.parent.iterdir():
        if source.is_dir() and not (here / source.name).exists():
            (here / source.name).symlink_to(source, target_is_directory=True)
    charts = tmp_path / "statecharts"
    if not charts.exists():
        charts.symlink_to(ROOT / "statecharts", target_is_directory=True)
    text = config.read_text()
    if _LISTEN.search(text):
        text = _LISTEN.sub(lambda m: f"{m.group(1)}listen: [{endpoint}]", text, count=1)
    else:
        assert not re.search(r"^transport:", text, re.MULTILINE), f"{config}: transport " \
            "section without a listen list; give this helper one to replace"
        text += f"\ntransport:\n  listen: [{endpoint}]\n"
    path = here / (name or config.name)
    path.write_text(text)
    return path


def endpoint_of(config: Path) -> str:
    """The first endpoint ``config``'s stack listens on (what ``bar mode --connect`` needs)."""
    found = _LISTEN.search(config.read_text())
    assert found, f"{config} names no listen endpoint"
    inner = found.group(0).split("[", 1)[1].rstrip("]")
    return inner.split(",")[0].strip()
