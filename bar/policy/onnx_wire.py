"""An ONNX file's ``metadata_props`` and graph signature, read from its protobuf bytes.

``bar validate`` reads every policy's metadata and its inputs and outputs. The ``onnx``
package takes about a second to import (ml_dtypes and its C++ extension), and ``onnx.load``
parses the whole graph with its weights, to give back a few strings and shapes. Those are
a handful of fields of ``ModelProto`` (onnx/onnx.proto):

* ``metadata_props = 14``: ``StringStringEntryProto {key = 1, value = 2}``;
* ``graph = 7``: ``GraphProto {initializer = 5 (TensorProto, name = 8), input = 11,
  output = 12}``, each a ``ValueInfoProto {name = 1, type = 2}``, ``TypeProto
  {tensor_type = 1}``, ``Tensor {elem_type = 1, shape = 2}``, ``TensorShapeProto {dim = 1}``,
  ``Dimension {dim_value = 1, dim_param = 2}``.

Reading those fields and stepping over every other one by its length finds them without
either cost. ``tests/unit/policy/test_onnx_wire.py`` checks both against ``onnx.load`` on
generated files and on the published policies bar reads.
"""

from __future__ import annotations

import mmap
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

METADATA_PROPS = 14
"""``ModelProto.metadata_props`` (onnx/onnx.proto)."""
GRAPH = 7
"""``ModelProto.graph``."""
_INITIALIZER, _INPUT, _OUTPUT = 5, 11, 12
"""``GraphProto`` fields."""
_TENSOR_NAME = 8
"""``TensorProto.name``."""
_VARINT, _FIXED64, _LENGTH, _FIXED32 = 0, 1, 2, 5


class OnnxFormatError(ValueError):
    """The file is not a well-formed protobuf ``ModelProto``."""


def _varint(data: memoryview | bytes, at: int, end: int) -> tuple[int, int]:
    """The varint at ``at`` and the offset after it."""
    value = shift = 0
    while True:
        if at >= end:
            raise OnnxFormatError(f"truncated varint at byte {at}")
        byte = data[at]
        at += 1
        value |= (byte & 0x7F) << shift
        if byte < 0x80:
            return value, at
        shift += 7
        if shift >= 64:
            raise OnnxFormatError(f"varint longer than 10 bytes at byte {at}")


def _fields(data: memoryview | bytes, start: int, end: int) -> Iterator[tuple[int, int, int, int]]:
    """Each field of the message in ``data[start:end]``: (number, wire type, value start,
    value end); a varint or fixed field's value is its bytes."""
    at = start
    while at < end:
        tag_at = at
        tag, at = _varint(data, at, end)
        number, wire = tag >> 3, tag & 7
        if number == 0:
            raise OnnxFormatError(f"field number 0 at byte {tag_at}")
        if wire == _VARINT:
            _, after = _varint(data, at, end)
        elif wire == _FIXED64:
            after = at + 8
        elif wire == _FIXED32:
            after = at + 4
        elif wire == _LENGTH:
            length, at = _varint(data, at, end)
            after = at + length
        else:
            raise OnnxFormatError(f"wire type {wire} (field {number}) at byte {tag_at}")
        if after > end:
            raise OnnxFormatError(f"field {number} at byte {tag_at} runs past the end "
                                  f"({after} > {end})")
        yield number, wire, at, after
        at = after


def _text(data: memoryview | bytes, start: int, end: int, what: str) -> str:
    try:
        return bytes(data[start:end]).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise OnnxFormatError(f"{what} at byte {start} is not UTF-8: {exc}") from None


ValueInfo = tuple[str, int, list[int | str | None]]
"""A graph input or output: name, ONNX element type number, dimensions."""


def _signed64(value: int) -> int:
    """A varint read as int64 (negative numbers are ten-byte two's complement)."""
    return value - (1 << 64) if value >= 1 << 63 else value


def _value_info(data: memoryview | bytes, start: int, end: int) -> ValueInfo:
    """name, elem_type (0 when not a tensor), dims of a ``ValueInfoProto``."""
    name, elem_type, dims = "", 0, []
    for number, wire, a, b in _fields(data, start, end):
        if number == 1 and wire == _LENGTH:
            name = _text(data, a, b, "a tensor name")
        elif number == 2 and wire == _LENGTH:  # TypeProto
            for t_number, t_wire, ta, tb in _fields(data, a, b):
                if t_number != 1 or t_wire != _LENGTH:  # not tensor_type
                    continue
                for f_number, f_wire, fa, fb in _fields(data, ta, tb):
                    if f_number == 1 and f_wire == _VARINT:
                        elem_type = _varint(data, fa, fb)[0]
                    elif f_number == 2 and f_wire == _LENGTH:  # TensorShapeProto
                        dims = [_dimension(data, da, db)
                                for d_number, d_wire, da, db in _fields(data, fa, fb)
                                if d_number == 1 and d_wire == _LENGTH]
    return name, elem_type, dims


def _dimension(data: memoryview | bytes, start: int, end: int) -> int | str | None:
    """A ``Dimension``: its fixed size, its symbolic name, or None (unknown)."""
    dim: int | str | None = None
    for number, wire, a, b in _fields(data, start, end):
        if number == 1 and wire == _VARINT:
            dim = _signed64(_varint(data, a, b)[0])
        elif number == 2 and wire == _LENGTH:
            dim = _text(data, a, b, "a dimension name")
    return dim


def signature_of(data: memoryview | bytes) -> tuple[list[ValueInfo], list[ValueInfo]]:
    """The graph's inputs that are not initializers, and its outputs."""
    inputs: list[ValueInfo] = []
    outputs: list[ValueInfo] = []
    initializers: set[str] = set()
    for number, wire, start, end in _fields(data, 0, len(data)):
        if number != GRAPH or wire != _LENGTH:
            continue
        for g_number, g_wire, a, b in _fields(data, start, end):
            if g_wire != _LENGTH:
                continue
            if g_number == _INPUT:
                inputs.append(_value_info(data, a, b))
            elif g_number == _OUTPUT:
                outputs.append(_value_info(data, a, b))
            elif g_number == _INITIALIZER:
                for t_number, t_wire, ta, tb in _fields(data, a, b):
                    if t_number == _TENSOR_NAME and t_wire == _LENGTH:
                        initializers.add(_text(data, ta, tb, "an initializer name"))
    return [i for i in inputs if i[0] not in initializers], outputs


def props_of(data: memoryview | bytes) -> dict[str, str]:
    """``metadata_props`` of a serialized ``ModelProto`` (a later duplicate key wins, as in
    ``{p.key: p.value for p in model.metadata_props}``)."""
    props: dict[str, str] = {}
    for number, wire, start, end in _fields(data, 0, len(data)):
        if number != METADATA_PROPS:
            continue
        if wire != _LENGTH:
            raise OnnxFormatError(f"metadata_props at byte {start} is not a message")
        key = value = ""
        for inner, inner_wire, a, b in _fields(data, start, end):
            if inner in (1, 2) and inner_wire == _LENGTH:
                if inner == 1:
                    key = _text(data, a, b, "a metadata_props key")
                else:
                    value = _text(data, a, b, "a metadata_props value")
        props[key] = value
    return props


def _read(path: str | Path, parse: Callable[[memoryview], T]) -> T:
    """``parse`` over the file's bytes, mapped (a policy's weights are never copied)."""
    with open(path, "rb") as file:
        size = file.seek(0, 2)
        if size == 0:
            raise OnnxFormatError("the file is empty")
        with mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ) as mapped:
            view = memoryview(mapped)
            try:
                return parse(view)
            finally:
                view.release()


def read_onnx_props(path: str | Path) -> dict[str, str]:
    """The ``metadata_props`` of the ONNX file at ``path`` (its graph is not parsed)."""
    return _read(path, props_of)


def read_signature(path: str | Path) -> tuple[list[ValueInfo], list[ValueInfo]]:
    """The graph inputs (initializers left out) and outputs of the ONNX file at ``path``."""
    return _read(path, signature_of)
