"""bar's own reader of ONNX metadata and graph signatures finds what ``onnx.load`` finds."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bar.policy import PolicyError
from bar.policy.engine import load_metadata
from bar.policy.onnx_model import graph_signature
from bar.policy.onnx_wire import (
    OnnxFormatError,
    ValueInfo,
    props_of,
    read_onnx_props,
    read_signature,
    signature_of,
)

from .policy_files import bar_policy, linear, save
from .real_policies import G1_DANCE, G1_FASTSAC, G1_PPO, T1_FASTSAC, T1_PPO

WEIGHTS = np.arange(6.0).reshape(3, 2)


def onnx_props(model: onnx.ModelProto) -> dict[str, str]:
    return {p.key: p.value for p in model.metadata_props}


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.text(max_size=40), st.text(max_size=300)), max_size=12))
def test_the_props_of_any_model_are_what_onnx_reads(entries: list[tuple[str, str]]) -> None:
    model = linear(WEIGHTS)
    for key, value in entries:  # duplicates and empty keys included: the later one wins
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    data = model.SerializeToString()
    assert props_of(data) == onnx_props(onnx.load_from_string(data))


def test_real_published_policies_read_the_same(holosoma_models: Path) -> None:
    for name in (G1_PPO, G1_FASTSAC, T1_PPO, T1_FASTSAC, G1_DANCE):
        path = holosoma_models / name
        expected = onnx_props(onnx.load(str(path), load_external_data=False))
        assert read_onnx_props(path) == expected, name
        assert expected, f"{name} has metadata_props to compare"


def test_a_policy_with_external_weights_is_read_without_its_data_file(tmp_path: Path) -> None:
    path = bar_policy(tmp_path / "ext.onnx", external=True)
    (tmp_path / "ext.onnx.data").unlink()  # metadata needs none of the weights
    props = read_onnx_props(path)
    assert "bar.policy.v1" in props


@pytest.mark.parametrize("cut", [1, 100, -3])  # inside a tag, the graph, the metadata
def test_a_truncated_file_is_a_located_format_error(tmp_path: Path, cut: int) -> None:
    whole = bar_policy(tmp_path / "whole.onnx").read_bytes()
    broken = tmp_path / "broken.onnx"
    broken.write_bytes(whole[:cut])
    with pytest.raises(Exception):  # noqa: B017 - protobuf's DecodeError: onnx refuses it too
        onnx.load_from_string(whole[:cut])
    with pytest.raises(OnnxFormatError, match="byte"):
        read_onnx_props(broken)
    with pytest.raises(PolicyError, match=r"broken\.onnx is not a readable ONNX file"):
        load_metadata(broken)


def test_an_empty_file_says_so(tmp_path: Path) -> None:
    empty = tmp_path / "empty.onnx"
    empty.write_bytes(b"")
    with pytest.raises(OnnxFormatError, match="empty"):
        read_onnx_props(empty)


def test_a_key_that_is_not_utf8_is_refused() -> None:
    # field 14, length 4: entry {field 1, length 2: 0xff 0xfe}
    with pytest.raises(OnnxFormatError, match="not UTF-8"):
        props_of(bytes([14 << 3 | 2, 4, 1 << 3 | 2, 2, 0xFF, 0xFE]))


def test_reading_props_imports_no_onnx(tmp_path: Path) -> None:
    path = save(linear(WEIGHTS, props={"a": "b"}), tmp_path / "p.onnx")
    code = ("import sys; from bar.policy.readers import read_onnx_props; "
            f"assert read_onnx_props({str(path)!r}) == {{'a': 'b'}}; "
            "assert 'onnx' not in sys.modules, 'onnx was imported'")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr


def onnx_signature(model: onnx.ModelProto) -> tuple[list[ValueInfo], list[ValueInfo]]:
    """The reference: what onnx's own parser says the graph's inputs and outputs are."""
    initializers = {i.name for i in model.graph.initializer}

    def info(value: onnx.ValueInfoProto) -> ValueInfo:
        t = value.type.tensor_type
        dims: list[int | str | None] = [
            int(d.dim_value) if d.HasField("dim_value")
            else d.dim_param if d.HasField("dim_param") else None
            for d in t.shape.dim
        ]
        return value.name, int(t.elem_type), dims

    return ([info(v) for v in model.graph.input if v.name not in initializers],
            [info(v) for v in model.graph.output])


DIMS = st.lists(st.one_of(st.integers(-(2**63), 2**63 - 1), st.text(min_size=1, max_size=8),
                          st.none()), max_size=4)
TENSORS = st.lists(st.tuples(st.text(max_size=12), st.sampled_from([0, 1, 7, 10, 11, 16]), DIMS),
                   max_size=4)


@settings(max_examples=60, deadline=None)
@given(TENSORS, TENSORS, st.booleans())
def test_the_signature_of_any_graph_is_what_onnx_reads(
    inputs: list[ValueInfo], outputs: list[ValueInfo], initializer_as_input: bool
) -> None:
    def value_info(name: str, elem_type: int, dims: list[int | str | None]) -> onnx.ValueInfoProto:
        v = onnx.ValueInfoProto()
        v.name = name
        if elem_type or dims:
            tensor = v.type.tensor_type
            tensor.elem_type = elem_type
            shape = tensor.shape
            shape.SetInParent()
            for d in dims:
                dim = shape.dim.add()
                if isinstance(d, int):
                    dim.dim_value = d
                elif isinstance(d, str):
                    dim.dim_param = d
        return v

    model = linear(WEIGHTS)  # its weights are initializers; add the tensors around them
    model.graph.input.extend(value_info(*i) for i in inputs)
    model.graph.output.extend(value_info(*o) for o in outputs)
    if initializer_as_input:  # IR < 4 exporters list every weight as an input too
        for init in model.graph.initializer:
            model.graph.input.append(value_info(init.name, 1, list(init.dims)))
    data = model.SerializeToString()
    assert signature_of(data) == onnx_signature(onnx.load_from_string(data))


def test_real_published_policies_have_the_same_signature(holosoma_models: Path) -> None:
    for name in (G1_PPO, G1_FASTSAC, T1_PPO, T1_FASTSAC, G1_DANCE):
        path = holosoma_models / name
        expected = onnx_signature(onnx.load(str(path), load_external_data=False))
        assert read_signature(path) == expected, name
        inputs, outputs = graph_signature(path)  # what bar validate shows
        assert [(i.name, i.shape) for i in inputs] == [(n, tuple(d)) for n, _, d in expected[0]]
        assert all(i.dtype == "float32" for i in inputs + outputs), name


def test_checking_a_policy_imports_no_onnx(tmp_path: Path) -> None:
    path = bar_policy(tmp_path / "p.onnx")
    code = ("import sys; from bar.policy.onnx_model import graph_signature; "
            "from bar.policy.engine import load_metadata; "
            f"ins, outs = graph_signature({str(path)!r}); load_metadata({str(path)!r}); "
            "assert len(ins) == 1 and len(outs) == 1, (ins, outs); "
            "assert 'onnx' not in sys.modules, 'onnx was imported'")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
