"""The chart exporters: Mermaid, DOT, SVG, SCXML, and the diagram embedded in the docs."""

from __future__ import annotations

import itertools
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pydot
import pytest
from statemachine import StateChart
from statemachine.graph import iterate_states
from statemachine.io import load

from bar.errors import BarError
from bar.modes.export import (
    BAR_NS,
    DOCS_BEGIN,
    DOCS_END,
    ERROR_EVENT,
    GRAPHVIZ_MISSING,
    REGENERATE,
    SCXML_NS,
    DiagramError,
    GraphvizMissing,
    embedded_mermaid,
    to_dot,
    to_mermaid,
    to_scxml,
    to_svg,
    update_docs,
)
from bar.modes.machine import build_machine_class
from bar.modes.spec import Chart, load_chart, parse_chart

REPO = Path(__file__).resolve().parents[3]
SHIPPED = REPO / "statecharts" / "mode_manager.yaml"
DOCS = REPO / "docs" / "statechart.md"

# Deeper nesting, a list source, a negated guard, a fallback into a compound's own child.
NESTED = """\
statechart:
  name: nested
  initial: idle
  error_state: idle
  states:
    idle: {controller: zero_c}
    run:
      initial: low
      states:
        low: {controller: low_c}
        high:
          initial: warm
          states:
            warm: {controller: warm_c}
            hot: {controller: hot_c}
    done: {final: true, controller: zero_c}
  transitions:
    - {event: up, source: idle, target: run}
    - {event: up, source: low, target: high, guard: safety_ok}
    - {event: heat, source: warm, target: hot, guard: "not safety_ok"}
    - {event: down, source: [high, low], target: idle, kind: safety}
    - {event: cool, source: high, target: warm, kind: fallback}
    - {event: quit, source: any, target: done}
"""

PREFIX = {"intent": "", "safety": "⚠ ", "fallback": "↩ "}
DOT_STYLE = {
    "intent": ("solid", "black"),
    "safety": ("dashed", "red"),
    "fallback": ("dotted", "blue"),
    "error": ("dashed", "darkorange"),
}


@pytest.fixture(scope="module")
def shipped() -> Chart:
    return load_chart(SHIPPED)


@pytest.fixture(scope="module")
def nested() -> Chart:
    return parse_chart(NESTED, "nested.yaml")


@pytest.fixture(params=["shipped", "nested"])
def chart(request: pytest.FixtureRequest) -> Chart:
    return request.getfixturevalue(request.param)  # type: ignore[no-any-return]


def expected_edges(chart: Chart) -> list[tuple[str, str, str, str | None, str]]:
    """(source, target, event, guard, kind), written out from the spec, not the exporter."""
    out = []
    for t in chart.spec.transitions:
        for src in chart.expand_sources(t):
            out.append((src, t.target, t.event, t.guard, t.kind))
    return out


def error_sources(chart: Chart) -> list[str]:
    return [s for s in chart.top_level() if not chart.states[s].spec.final]


def label(event: str, guard: str | None) -> str:
    return f"{event} [{guard}]" if guard else event


# --------------------------------------------------------------------------- Mermaid

def test_mermaid_is_a_state_diagram_with_initial_and_final(shipped: Chart) -> None:
    text = to_mermaid(shipped)
    lines = [line.strip() for line in text.splitlines()]
    assert "stateDiagram-v2" in lines
    assert "[*] --> zero_torque" in lines
    assert "finished --> [*]" in lines
    assert "[*] --> standby" in lines  # the compound's initial child


def test_mermaid_shows_every_state_with_its_controller(chart: Chart) -> None:
    lines = [line.strip() for line in to_mermaid(chart).splitlines()]
    for sid, info in chart.states.items():
        if info.is_compound:
            assert f"state {sid} {{" in lines
        else:
            assert f"{sid} : {info.spec.controller}" in lines, sid


def test_mermaid_nests_compound_states(shipped: Chart) -> None:
    lines = [line.strip() for line in to_mermaid(shipped).splitlines()]
    begin = lines.index("state stiff {")
    end = begin + lines[begin:].index("}")
    inside = lines[begin + 1:end]
    for child in ("standby", "remote", "locomotion"):
        assert any(line.startswith(f"{child} : ") for line in inside)
    # Mermaid moves a state into the last block that mentions it: outside edges stay out.
    assert not any("damping" in line for line in inside)
    assert "standby --> remote : start_remote [standby_finished]" in inside


def test_mermaid_shows_every_transition_with_its_guard_and_kind(chart: Chart) -> None:
    lines = [line.strip() for line in to_mermaid(chart).splitlines()]
    for src, dst, event, guard, kind in expected_edges(chart):
        assert f"{src} --> {dst} : {PREFIX[kind]}{label(event, guard)}" in lines
    for src in error_sources(chart):
        assert f"{src} --> {chart.spec.error_state} : ✖ {ERROR_EVENT}" in lines


def test_mermaid_safety_and_fallback_edges_differ_from_intents(shipped: Chart) -> None:
    edges = [line.strip() for line in to_mermaid(shipped).splitlines() if " --> " in line
             and "[*]" not in line]
    labels = {line.split(" : ", 1)[1] for line in edges}
    assert "⚠ safety_fault" in labels
    assert {"↩ fallback"} <= labels
    intents = [lbl for lbl in labels if lbl.split()[0] in {
        "damp", "load", "start_remote", "start_locomotion", "quit"}]
    assert intents and not any(lbl[0] in "⚠↩✖" for lbl in intents)
    assert "linkStyle" not in to_mermaid(shipped)  # not a state-diagram statement
    assert "class damping errorstate" in to_mermaid(shipped)


def test_mermaid_without_error_edges(shipped: Chart) -> None:
    edges = [line for line in to_mermaid(shipped, errors=False).splitlines() if " --> " in line]
    assert edges and not any(ERROR_EVENT in line for line in edges)


# --------------------------------------------------------------------------- DOT

def _graph(text: str) -> pydot.Dot:
    graphs = pydot.graph_from_dot_data(text)
    assert graphs is not None and len(graphs) == 1
    return graphs[0]


def _all(graph: Any, what: str) -> list[Any]:
    items = list(getattr(graph, f"get_{what}")())
    for sub in graph.get_subgraphs():
        items += _all(sub, what)
    return items


def _unq(value: str | None) -> str | None:
    return value[1:-1] if value and value.startswith('"') else value


def test_dot_parses_with_pydot(chart: Chart) -> None:
    graph = _graph(to_dot(chart))
    assert _unq(graph.get_name()) == chart.spec.name
    assert graph.get_attributes().get("compound") == "true"


def test_dot_labels_every_state_with_its_controller(chart: Chart) -> None:
    graph = _graph(to_dot(chart))
    nodes = {_unq(n.get_name()): n for n in _all(graph, "nodes")}
    clusters = {_unq(s.get_name()): s for s in _all(graph, "subgraphs")}
    for sid, info in chart.states.items():
        if info.is_compound:
            assert f"cluster_{sid}" in clusters, sid
            continue
        node_label = _unq(nodes[sid].get("label"))
        assert node_label is not None
        assert node_label.split("\\n")[:2] == [sid, info.spec.controller], sid
    assert "cluster_legend" in clusters


def _dot_edges(chart: Chart) -> list[dict[str, str | None]]:
    out = []
    for e in _all(_graph(to_dot(chart)), "edges"):
        attrs = {k: _unq(v) for k, v in e.get_attributes().items()}
        attrs["tail"], attrs["head"] = _unq(e.get_source()), _unq(e.get_destination())
        out.append(attrs)
    return [e for e in out if not str(e["tail"]).startswith(("__legend", "__start"))]


def _endpoint(chart: Chart, sid: str) -> str:
    return f"__anchor_{sid}" if chart.states[sid].is_compound else sid


def test_dot_has_every_transition_with_its_guard_and_style(chart: Chart) -> None:
    edges = _dot_edges(chart)
    wanted = expected_edges(chart) + [
        (s, chart.spec.error_state, ERROR_EVENT, None, "error") for s in error_sources(chart)
    ]
    assert len(edges) == len(wanted)
    for src, dst, event, guard, kind in wanted:
        matches = [e for e in edges if e["tail"] == _endpoint(chart, src)
                   and e["head"] == _endpoint(chart, dst) and e["label"] == label(event, guard)]
        assert len(matches) == 1, (src, dst, event)
        (e,) = matches
        assert (e["style"], e["color"]) == DOT_STYLE[kind], (src, dst, event)
        if chart.states[src].is_compound and src not in chart.ancestors(dst):
            assert e["ltail"] == f"cluster_{src}"
        if chart.states[dst].is_compound and dst not in chart.ancestors(src):
            assert e["lhead"] == f"cluster_{dst}"


def test_dot_safety_edges_are_styled_unlike_intents(shipped: Chart) -> None:
    edges = _dot_edges(shipped)
    styles = {e["label"]: (e["style"], e["color"]) for e in edges}
    assert styles["safety_fault"] == ("dashed", "red")
    assert styles["damp"] == ("solid", "black")
    assert styles["fallback"] == ("dotted", "blue")
    assert len({v for k, v in styles.items() if k != ERROR_EVENT}) == 3


def test_dot_has_a_legend_of_every_edge_kind(shipped: Chart) -> None:
    legend = [e for e in _all(_graph(to_dot(shipped)), "edges")
              if _unq(e.get_source()).startswith("__legend")]
    got = {(_unq(e.get("style")), _unq(e.get("color"))) for e in legend}
    assert got == set(DOT_STYLE.values())
    assert "legend" not in to_dot(shipped, legend=False)


def test_dot_escapes_quotes_and_backslashes() -> None:
    chart = parse_chart(NESTED)
    chart.spec.name = 'a "b" \\ c'
    chart.spec.transitions[1].guard = 'x == "y"'
    graph = _graph(to_dot(chart))
    assert _unq(graph.get_name()) == 'a \\"b\\" \\\\ c'
    assert any(_unq(e.get("label")) == 'up [x == \\"y\\"]' for e in _all(graph, "edges"))


# --------------------------------------------------------------------------- SVG

@pytest.mark.skipif(shutil.which("dot") is None,
                    reason="Graphviz's dot is not installed (apt-get install graphviz)")
def test_svg_is_rendered_by_graphviz(shipped: Chart) -> None:
    svg = to_svg(shipped)
    root = ET.fromstring(svg.encode())
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    for sid in shipped.states:
        assert f">{sid}</text>" in svg


def test_svg_without_graphviz_says_so_plainly(
    shipped: Chart, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # a directory with no dot in it
    with pytest.raises(GraphvizMissing) as info:
        to_svg(shipped)
    assert isinstance(info.value, BarError)
    assert str(info.value) == GRAPHVIZ_MISSING
    assert "apt-get install graphviz" in str(info.value)
    assert "mermaid and dot formats work without it" in str(info.value)


# --------------------------------------------------------------------------- SCXML

def test_scxml_is_a_w3c_document(shipped: Chart) -> None:
    root = ET.fromstring(to_scxml(shipped).encode())
    assert root.tag == f"{{{SCXML_NS}}}scxml"
    assert root.get("version") == "1.0"
    assert root.get("name") == "mode_manager"
    assert root.get("initial") == "zero_torque"
    s = f"{{{SCXML_NS}}}"
    stiff = root.find(f"{s}state[@id='stiff']")
    assert stiff is not None and stiff.get("initial") == "standby"
    assert [c.get("id") for c in stiff.findall(f"{s}state")] == ["standby", "remote", "locomotion"]
    final = root.find(f"{s}final")
    assert final is not None and final.get("id") == "finished"
    standby = stiff.find(f"{s}state[@id='standby']")
    assert standby is not None
    assert standby.get(f"{{{BAR_NS}}}controller") == "standby_controller"
    kinds = {t.get("event"): t.get(f"{{{BAR_NS}}}kind") for t in root.iter(f"{s}transition")}
    assert kinds["safety_fault"] == "safety"
    assert kinds["fallback"] == "fallback"
    assert kinds[ERROR_EVENT] == "error"
    conds = {t.get("event"): t.get("cond") for t in root.iter(f"{s}transition")}
    assert conds["start_remote"] == "standby_finished"
    assert conds["load"] == "safety_ok"


def test_scxml_escapes_guards_and_names() -> None:
    guard = "safety_ok and level < 3 & \"x\" > 'y'"
    chart = parse_chart(NESTED)
    chart.spec.name = '<a & "b">'
    chart.spec.transitions[2].guard = guard
    root = ET.fromstring(to_scxml(chart).encode())
    assert root.get("name") == '<a & "b">'
    conds = [t.get("cond") for t in root.iter(f"{{{SCXML_NS}}}transition") if t.get("cond")]
    assert guard in conds


def _model(standby_finished: bool, safety_ok: bool) -> Any:
    class Model:
        def __init__(self) -> None:
            self.standby_finished = standby_finished
            self.safety_ok = safety_ok

        def request_switch(self, target: Any) -> None:
            pass

        def log_error(self, error: BaseException | None = None, source: Any = None) -> None:
            pass

    return Model()


def fingerprint(cls: type[StateChart]) -> tuple[set[Any], set[Any]]:
    """(state id, parent id, final) and (source, targets, events, cond) of a machine class."""
    states = {(s.id, s.parent and s.parent.id, s.final) for s in iterate_states(cls.states)}
    transitions = {
        (t.source.id, tuple(x.id for x in t.targets), tuple(map(str, t.events)),
         tuple((str(getattr(c.func, "action", c.func)), c.expected_value) for c in t.cond))
        for s in iterate_states(cls.states) for t in s.transitions if not t.initial
    }
    return states, transitions


def test_scxml_loads_with_the_same_states_and_transitions(chart: Chart) -> None:
    loaded = load(to_scxml(chart), format="scxml")
    built = build_machine_class(chart)
    got, want = fingerprint(loaded), fingerprint(built)
    assert got[0] == want[0], got[0] ^ want[0]
    assert got[1] == want[1], got[1] ^ want[1]
    assert any(ERROR_EVENT in t[2] for t in got[1])


def test_scxml_machine_behaves_like_the_built_one(chart: Chart) -> None:
    """Every event sequence up to length 4, under every guard value: same configuration.

    Both machines are deterministic and their models hold no state, so what a sequence
    does next depends only on the configuration it has reached. Extending one
    representative sequence per configuration reached at each length therefore covers
    every sequence of that length (8^4 = 4096 for the shipped chart) without replaying
    each one; every prefix of every replayed sequence is compared as well.
    """
    loaded = load(to_scxml(chart), format="scxml")
    built = build_machine_class(chart)
    events = [e.id for e in built.events]
    assert sorted(events) == sorted(e.id for e in loaded.events)
    assert ERROR_EVENT in events
    for standby_finished, safety_ok in itertools.product([False, True], repeat=2):

        def run(seq: tuple[str, ...], sf: bool = standby_finished,
                ok: bool = safety_ok) -> tuple[Any, ...]:
            a = built(model=_model(sf, ok))
            b = loaded(model=_model(sf, ok))
            for i, event in enumerate(seq):
                a.send(event)
                b.send(event)
                here = (sorted(a.configuration_values), a.is_terminated)
                there = (sorted(b.configuration_values), b.is_terminated)
                assert here == there, (seq[: i + 1], sf, ok)
            return tuple(sorted(a.configuration_values)), a.is_terminated

        frontier: dict[tuple[Any, ...], tuple[str, ...]] = {run(()): ()}
        reached_any = set(frontier)
        for _length in range(4):
            nxt: dict[tuple[Any, ...], tuple[str, ...]] = {}
            for prefix in frontier.values():
                for event in events:
                    seq = (*prefix, event)
                    nxt.setdefault(run(seq), seq)
            frontier = nxt
            reached_any |= set(nxt)
        assert len(reached_any) > 2, (standby_finished, safety_ok)


# --------------------------------------------------------------------------- docs

def test_docs_diagram_is_not_stale() -> None:
    text = DOCS.read_text(encoding="utf-8")
    embedded = embedded_mermaid(text)
    assert embedded is not None, (
        f"docs/statechart.md has no ```mermaid block between {DOCS_BEGIN} and {DOCS_END}; "
        f"add the markers and run: {REGENERATE}")
    assert embedded == to_mermaid(load_chart(SHIPPED)), (
        "docs/statechart.md shows a diagram that differs from statecharts/mode_manager.yaml; "
        f"regenerate it with: {REGENERATE}")


def _docs_tree(root: Path, body: str) -> Path:
    (root / "statecharts").mkdir()
    (root / "docs").mkdir()
    shutil.copy(SHIPPED, root / "statecharts" / "mode_manager.yaml")
    md = root / "docs" / "statechart.md"
    md.write_text(body, encoding="utf-8")
    return md


def test_update_docs_rewrites_only_the_marked_block(tmp_path: Path) -> None:
    md = _docs_tree(tmp_path, f"# Title\n\n{DOCS_BEGIN}\nold\n{DOCS_END}\n\ntail\n")
    assert md in update_docs(tmp_path, check=True)
    assert md in update_docs(tmp_path)
    text = md.read_text(encoding="utf-8")
    assert text.startswith("# Title\n\n") and text.endswith("\n\ntail\n")
    assert embedded_mermaid(text) == to_mermaid(load_chart(SHIPPED))
    assert update_docs(tmp_path, check=True) == []
    assert md not in update_docs(tmp_path)
    if shutil.which("dot") is not None:
        assert (tmp_path / "docs" / "statechart.svg").is_file()


def test_update_docs_needs_the_markers(tmp_path: Path) -> None:
    _docs_tree(tmp_path, "# no markers\n")
    with pytest.raises(DiagramError, match="markers"):
        update_docs(tmp_path)
