"""Build small ONNX policies from weights given in code, with the ``onnx`` helpers.

For the demo policy (``scripts/build_demo_policy.py``), the tests and the benchmark: an
MLP ``y = W_k(…tanh(W_1 x + b_1)…) + b_k``, optionally clipped, one float32 input
``obs`` [batch, in] and one output ``actions`` [batch, out]. Nothing here is learned: the
caller chooses every weight.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

OPSET = 17


def mlp_policy(
    layers: Sequence[tuple[NDArray[np.floating], NDArray[np.floating]]],
    clip: float | None = None,
    metadata: Mapping[str, str] | None = None,
    input_name: str = "obs",
    output_name: str = "actions",
) -> object:
    """An ONNX ModelProto: tanh between layers, linear last layer, optional Clip.

    ``layers`` are (W, b) with W shaped (in, out) — ``x @ W + b`` — and b shaped (out,).
    ``metadata`` goes into ``metadata_props`` as given.
    """
    from onnx import TensorProto, helper, numpy_helper

    nodes = []
    initializers = []
    current = input_name
    for k, (w, b) in enumerate(layers):
        w32 = np.asarray(w, dtype=np.float32)
        b32 = np.asarray(b, dtype=np.float32)
        initializers += [numpy_helper.from_array(w32, f"W{k}"),
                         numpy_helper.from_array(b32, f"b{k}")]
        last = k == len(layers) - 1
        out = output_name if last and clip is None else f"h{k}"
        nodes.append(helper.make_node("Gemm", [current, f"W{k}", f"b{k}"], [out]))
        current = out
        if not last:
            nodes.append(helper.make_node("Tanh", [current], [f"t{k}"]))
            current = f"t{k}"
    if clip is not None:
        initializers += [numpy_helper.from_array(np.array(-clip, np.float32), "clip_lo"),
                         numpy_helper.from_array(np.array(clip, np.float32), "clip_hi")]
        nodes.append(helper.make_node("Clip", [current, "clip_lo", "clip_hi"], [output_name]))
    n_in = int(np.asarray(layers[0][0]).shape[0])
    n_out = int(np.asarray(layers[-1][0]).shape[1])
    graph = helper.make_graph(
        nodes, "bar_policy",
        [helper.make_tensor_value_info(input_name, TensorProto.FLOAT, ["batch", n_in])],
        [helper.make_tensor_value_info(output_name, TensorProto.FLOAT, ["batch", n_out])],
        initializers,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="bar")
    model.ir_version = 8
    for key, value in (metadata or {}).items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    return model
