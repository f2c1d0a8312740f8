"""bar's import graph: layered packages, no cycles (issue 10).

Every module under bar/ is parsed with ``ast``; every ``import``/``from ... import`` counts,
at module level, inside functions and under ``TYPE_CHECKING`` alike, because each is a
dependency a reader has to follow. Each module maps to its package (``bar/policy/engine.py``
→ ``policy``; a top-level module such as ``bar/msgs.py`` is its own unit), and the packages
must respect :data:`LAYERS`: a package may import its own layer (without a cycle) and the
layers below it, never one above. A new package must be given a layer here.

The edges that break these rules today are listed, each with the reason and where it gets
fixed, in :data:`KNOWN_EXCEPTIONS`; the test fails on any other, and on an exception that
no longer exists (so the list only shrinks).
"""

from __future__ import annotations

import ast
import collections
from functools import cache
from pathlib import Path

BAR = Path(__file__).resolve().parents[2] / "bar"

LAYERS: list[set[str]] = [
    # base modules at bar/ top level: each imports only other base modules
    {"errors", "fast_numpy", "msgs", "qos", "spec", "suggest", "topics", "version"},
    {"files"},  # reading a file a person wrote: YAML with positions, located schema errors
    {"transport"},
    {"control"},
    {"policy"},  # a library: no config, no controller, no runner (runners are runtime)
    {"controllers", "hardware", "safety", "input"},
    {"modes"},  # the chart and the mode manager; its params are a spec like safety's
    {"config"},  # the robot file: composes every package's spec
    {"validation"},
    {"runtime"},  # the stack, the loop, and the applications: policy runners
    # records or serves a running ControlLoop, so above runtime; only the CLI uses them
    {"record", "ros2", "introspect"},
    {"cli"},
    {"bar"},  # bar/__init__.py: the public facade
]
RANK = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}

KNOWN_EXCEPTIONS: set[tuple[str, str]] = {
    # (importing module, imported module). Each one is tracked in issue 10.
}


def module_name(path: Path, root: Path) -> str:
    """``bar.policy.engine`` for ``bar/policy/engine.py``; a package is its ``__init__``."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def unit_of(module: str) -> str:
    """The package (or top-level module) ``module`` belongs to: ``bar.policy.x`` → policy."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module → the bar modules it imports (anywhere in its body)."""
    files = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    top = root.name

    def known(name: str) -> str:
        while name not in files and "." in name:
            name = name.rsplit(".", 1)[0]
        return name

    graph: dict[str, set[str]] = {}
    for module, path in files.items():
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets |= {known(a.name) for a in node.names
                            if a.name == top or a.name.startswith(top + ".")}
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = module.split(".") if is_package else module.split(".")[:-1]
                    base = base[:len(base) - node.level + 1]
                    source = ".".join([*base, *([node.module] if node.module else [])])
                else:
                    source = node.module or ""
                if source != top and not source.startswith(top + "."):
                    continue
                for alias in node.names:  # `from bar.x import y` may import module bar.x.y
                    sub = f"{source}.{alias.name}"
                    targets.add(sub if sub in files else known(source))
        targets.discard(module)
        graph[module] = targets
    return graph


@cache
def bar_graph() -> dict[str, frozenset[str]]:
    """bar's own import graph, without the known exceptions."""
    graph = import_graph(BAR)
    return {m: frozenset(t for t in ts if (m, t) not in KNOWN_EXCEPTIONS)
            for m, ts in graph.items()}


def upward_imports(graph: dict[str, frozenset[str]] | dict[str, set[str]]) -> list[str]:
    """``a → b`` for each import from a lower layer into a higher one."""
    return sorted(f"{m} → {t}" for m, ts in graph.items() for t in ts
                  if RANK[unit_of(m)] < RANK[unit_of(t)])


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def package_graph(graph: dict[str, frozenset[str]] | dict[str, set[str]]) -> dict[str, set[str]]:
    """Package → the other packages it imports."""
    out: dict[str, set[str]] = collections.defaultdict(set)
    for m, ts in graph.items():
        out[unit_of(m)] |= {unit_of(t) for t in ts} - {unit_of(m)}
    return dict(out)


# ------------------------------------------------------------------------------- bar


def test_every_package_has_a_layer() -> None:
    units = {unit_of(m) for m in bar_graph()}
    assert units - set(RANK) == set(), "give the new package a layer in LAYERS"


def test_no_package_imports_a_higher_layer() -> None:
    assert upward_imports(bar_graph()) == []


def test_no_import_cycle_between_packages() -> None:
    assert cycles(package_graph(bar_graph())) == []


def test_no_import_cycle_between_modules() -> None:
    assert cycles({m: set(ts) for m, ts in bar_graph().items()}) == []


def test_every_known_exception_is_still_there() -> None:
    """When one is fixed, drop it from KNOWN_EXCEPTIONS so it cannot come back."""
    graph = import_graph(BAR)
    gone = sorted(f"{m} → {t}" for m, t in KNOWN_EXCEPTIONS if t not in graph.get(m, set()))
    assert gone == []


def test_the_policy_runners_live_in_runtime_and_policy_imports_no_runtime() -> None:
    graph = bar_graph()
    assert "bar.runtime.runner.policy" in graph and "bar.runtime.runner.piano" in graph
    assert not [m for m in graph if m in ("bar.policy.runner", "bar.policy.piano")]
    policy_imports = {unit_of(t) for m, ts in graph.items() if unit_of(m) == "policy"
                      for t in ts}
    assert policy_imports <= {"errors", "fast_numpy", "msgs", "qos", "spec", "suggest",
                              "topics", "files", "transport", "control", "policy"}


# ---------------------------------------------------------------- the checker itself


def write_tree(root: Path, files: dict[str, str]) -> Path:
    """A package ``bar`` under ``root`` with ``files`` (path → source)."""
    pkg = root / "bar"
    for rel, text in {"__init__.py": "", **files}.items():
        path = pkg / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return pkg


def test_an_import_inside_a_function_is_seen(tmp_path: Path) -> None:
    pkg = write_tree(tmp_path, {
        "policy/__init__.py": "",
        "policy/late.py": "def f():\n    from bar.runtime.loop import ControlLoop\n",
        "runtime/__init__.py": "",
        "runtime/loop.py": "ControlLoop = 1\n",
    })
    graph = import_graph(pkg)
    assert graph["bar.policy.late"] == {"bar.runtime.loop"}
    assert upward_imports(graph) == ["bar.policy.late → bar.runtime.loop"]


def test_relative_and_submodule_imports_resolve_to_modules(tmp_path: Path) -> None:
    pkg = write_tree(tmp_path, {
        "control/__init__.py": "from . import limits\n",
        "control/limits.py": "from ..transport import bus\n",
        "transport/__init__.py": "",
        "transport/bus.py": "import bar.errors\n",
        "errors.py": "",
    })
    graph = import_graph(pkg)
    assert graph["bar.control"] == {"bar.control.limits"}
    assert graph["bar.control.limits"] == {"bar.transport.bus"}
    assert graph["bar.transport.bus"] == {"bar.errors"}
    assert upward_imports(graph) == []


def test_a_cycle_is_found_between_packages_and_between_modules(tmp_path: Path) -> None:
    pkg = write_tree(tmp_path, {
        "hardware/__init__.py": "",
        "hardware/a.py": "from bar.safety.b import X\n",
        "safety/__init__.py": "",
        "safety/b.py": "if True:\n    import bar.hardware.a\nX = 1\n",
    })
    graph = import_graph(pkg)
    assert cycles(package_graph(graph)) == [["hardware", "safety"]]
    assert cycles(graph) == [["bar.hardware.a", "bar.safety.b"]]
