"""An ONNX policy file: its inputs and outputs, its session, and writing metadata into it.

The session runs on the CPU with one intra-op and one inter-op thread (a 500 Hz control
loop shares its core with nothing else of the policy's), sequentially, all graph
optimisations on. It is created once — :class:`OnnxPolicyModel` is built at configure
time, never in ``update()``. Files whose weights live in external data (``x.onnx.data``
beside ``x.onnx``) load as they are: onnxruntime and onnx resolve the data relative to
the model's directory.

The policy must have exactly one input, a float tensor of shape ``[batch, obs_dim]`` (or
``[obs_dim]``), and one output used as the action — the output named ``actions`` if there
is one, else the first — of shape ``[batch, action_dim]``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bar.files import regular_file_problem
from bar.policy.errors import PolicyError
from bar.policy.metadata import METADATA_KEY, PolicyMetadata

ACTION_OUTPUT = "actions"


@dataclass(frozen=True, slots=True)
class TensorInfo:
    """One input or output: name, element type, shape (None for a dynamic dimension)."""

    name: str
    dtype: str
    shape: tuple[int | str | None, ...]

    @property
    def last_dim(self) -> int | None:
        """The size of the last dimension if it is fixed."""
        if not self.shape:
            return None
        last = self.shape[-1]
        return last if isinstance(last, int) else None

    def __str__(self) -> str:
        dims = ", ".join("?" if d is None else str(d) for d in self.shape)
        return f"{self.name}: {self.dtype}[{dims}]"


def graph_signature(path: str | Path) -> tuple[list[TensorInfo], list[TensorInfo]]:
    """Inputs and outputs from the ONNX graph alone (no weights read, no session, and no
    ``onnx`` import: :mod:`bar.policy.onnx_wire`)."""
    from bar.policy.onnx_wire import read_signature

    unreadable = regular_file_problem(path)
    if unreadable:
        raise PolicyError(f"cannot read the policy file {path}: {unreadable}")
    try:
        inputs, outputs = read_signature(path)
    except Exception as exc:  # a corrupted or truncated file
        raise PolicyError(f"{path} is not a readable ONNX model (corrupted or truncated?): "
                          f"{type(exc).__name__}: {exc}") from None

    def info(name: str, elem_type: int, dims: list[int | str | None]) -> TensorInfo:
        return TensorInfo(name, ELEMENT_TYPES.get(elem_type, "?") if elem_type else "?",
                          tuple(dims))

    return [info(*v) for v in inputs], [info(*v) for v in outputs]


ELEMENT_TYPES = {
    1: "float32", 2: "uint8", 3: "int8", 4: "uint16", 5: "int16", 6: "int32", 7: "int64",
    8: "object", 9: "bool", 10: "float16", 11: "float64", 12: "uint32", 13: "uint64",
    14: "complex64", 15: "complex128", 16: "bfloat16", 17: "float8_e4m3fn",
    18: "float8_e4m3fnuz", 19: "float8_e5m2", 20: "float8_e5m2fnuz", 21: "uint4", 22: "int4",
    23: "float4_e2m1fn",
}
"""ONNX ``TensorProto.DataType`` → the numpy dtype name ``onnx.helper`` gives it."""


def signature_problems(
    inputs: list[TensorInfo], outputs: list[TensorInfo], obs_dim: int, action_dim: int
) -> list[str]:
    """Why these inputs/outputs do not fit an observation of ``obs_dim`` and ``action_dim``."""
    problems: list[str] = []
    if len(inputs) != 1:
        problems.append(
            f"the policy has {len(inputs)} inputs ({', '.join(i.name for i in inputs)}); bar "
            "feeds exactly one observation vector"
        )
    elif inputs[0].last_dim is not None and inputs[0].last_dim != obs_dim:
        problems.append(
            f"input {inputs[0].name} takes {inputs[0].last_dim} values; the observation terms "
            f"pack {obs_dim}"
        )
    if not outputs:
        problems.append("the policy has no output")
    else:
        out = action_output(outputs)
        if out.last_dim is not None and out.last_dim != action_dim:
            problems.append(
                f"output {out.name} gives {out.last_dim} actions; the metadata names "
                f"{action_dim} joints"
            )
    return problems


def action_output(outputs: list[TensorInfo]) -> TensorInfo:
    """The output used as the action."""
    return next((o for o in outputs if o.name == ACTION_OUTPUT), outputs[0])


def session_options() -> Any:
    """The ``onnxruntime.SessionOptions`` every policy session is made with (see above)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.log_severity_level = 3
    return options


class OnnxPolicyModel:
    """An onnxruntime session on one policy file, with a preallocated input."""

    def __init__(self, path: str | Path) -> None:
        import onnxruntime as ort

        self.path = Path(path)
        if not self.path.exists():
            raise PolicyError(f"policy file {self.path} does not exist")
        unreadable = regular_file_problem(self.path)  # a FIFO would block onnxruntime
        if unreadable:
            raise PolicyError(f"cannot read the policy file {self.path}: {unreadable}")
        try:
            self.session = ort.InferenceSession(
                str(self.path), session_options(), providers=["CPUExecutionProvider"]
            )
        except Exception as exc:  # onnxruntime raises its own untyped errors
            raise PolicyError(f"onnxruntime cannot load {self.path}: {exc}") from None
        self.inputs = [TensorInfo(i.name, _ort_type(i.type), tuple(_dim(d) for d in i.shape))
                       for i in self.session.get_inputs()]
        self.outputs = [TensorInfo(o.name, _ort_type(o.type), tuple(_dim(d) for d in o.shape))
                        for o in self.session.get_outputs()]
        meta = self.session.get_modelmeta().custom_metadata_map
        self.props: dict[str, str] = dict(meta)
        self.input_name = self.inputs[0].name if self.inputs else ""
        self.output_name = action_output(self.outputs).name if self.outputs else ""
        self._output_names = [self.output_name]
        self._feed: dict[str, NDArray[np.float32]] = {}
        self._binding: Any = None
        self.run_bound: Callable[[], object] | None = None
        """After :meth:`bind` with IOBinding: one inference into :attr:`bound_action`."""
        self.bound_action: NDArray[np.float32] | None = None
        """After :meth:`bind` with IOBinding: the flat action buffer ORT writes into."""
        self._action: NDArray[np.float32] | None = None
        self._action_shape: tuple[int, ...] | None = None
        self.input_dtype = np.float64 if self.inputs and self.inputs[0].dtype == "float64" \
            else np.float32

    def check(self, obs_dim: int, action_dim: int) -> None:
        """Raise :class:`PolicyError` unless the model takes ``obs_dim`` and gives ``action_dim``.

        Runs the model once on zeros, so an output whose size is only known at run time is
        checked too, and a model that does not run fails here rather than in the loop.
        """
        problems = signature_problems(self.inputs, self.outputs, obs_dim, action_dim)
        if problems:
            raise PolicyError(f"{self.path.name}: " + "; ".join(problems))
        if self.inputs[0].dtype not in ("float32", "float64"):
            raise PolicyError(f"{self.path.name}: input {self.input_name} is "
                              f"{self.inputs[0].dtype}; bar feeds float32 or float64")
        probe = np.zeros((1, obs_dim), dtype=self.input_dtype)
        if len(self.inputs[0].shape) == 1:
            probe = probe[0]
        try:
            out = self.session.run(self._output_names, {self.input_name: probe})[0]
        except Exception as exc:
            raise PolicyError(f"{self.path.name} does not run on an observation of "
                              f"{obs_dim} values: {exc}") from None
        self._action_shape = tuple(np.asarray(out).shape)
        if np.asarray(out).size != action_dim:
            raise PolicyError(f"{self.path.name}: output {self.output_name} gave "
                              f"{np.asarray(out).size} values; the metadata names "
                              f"{action_dim} joints")

    def bind(self, observation: NDArray[np.float32]) -> None:
        """Use ``observation`` (the packer's output buffer) as the input of every :meth:`run`.

        For a float32 model whose action shape :meth:`check` saw, input and output are bound
        once with ORT's IOBinding to preallocated buffers and never rebound: :meth:`run`
        (and :attr:`run_bound`) then convert no dict, allocate no output array, and cost
        about half of ``InferenceSession.run``. Otherwise (float64 input, no check yet) each
        run feeds the buffer through ``InferenceSession.run``.
        """
        if len(self.inputs[0].shape) == 1:
            observation = observation[0]
        self._feed = {self.input_name: observation}
        self._binding = None
        self.run_bound = None
        self.bound_action = None
        shape = self._action_shape
        if (shape is None or observation.dtype != np.float32 or self.input_dtype != np.float32
                or action_output(self.outputs).dtype != "float32"
                or not observation.flags.c_contiguous):
            return
        import onnxruntime as ort

        action = np.zeros(shape, dtype=np.float32)
        binding = self.session.io_binding()
        binding.bind_input(self.input_name, "cpu", 0, np.float32, list(observation.shape),
                           observation.ctypes.data)
        binding.bind_output(self.output_name, "cpu", 0, np.float32, list(shape),
                            action.ctypes.data)
        self._binding = binding
        self._observation = observation  # kept alive: ORT reads its memory
        self._action = action  # kept alive: ORT writes into its memory
        self._flat_action = action.reshape(-1)
        self.bound_action = self._flat_action
        self.run_bound = _bound_run(self.session, binding, ort.RunOptions())

    def run(self) -> NDArray[np.float32]:
        """One inference on the bound observation; the flat action.

        With IOBinding the array returned is the same buffer every step (overwritten by the
        next run): copy what must be kept.
        """
        if self.run_bound is not None:
            self.run_bound()
            return self._flat_action
        out: NDArray[np.float32] = self.session.run(self._output_names, self._feed)[0]
        return out.reshape(-1)


def _bound_run(session: Any, binding: Any, options: Any) -> Callable[[], object]:
    """A call of no argument that runs ``session`` on ``binding``, as cheaply as ORT allows.

    ``InferenceSession.run_with_iobinding`` is a Python wrapper that checks WebGPU graph
    capture (~3 µs a call) before calling the compiled session; a CPU-only session never
    captures, so the compiled method is called directly, its arguments fixed once by a
    ``functools.partial`` (a C-level call). An onnxruntime without those internals gets
    the public wrapper.
    """
    compiled = getattr(session, "_sess", None)
    native = getattr(binding, "_iobinding", None)
    method = getattr(compiled, "run_with_iobinding", None)
    if method is None or native is None:
        return partial(session.run_with_iobinding, binding, options)
    return partial(method, native, options)


def _dim(d: object) -> int | str | None:
    if isinstance(d, int):
        return d
    if isinstance(d, str):
        return d
    return None


def _ort_type(name: str) -> str:
    return {"tensor(float)": "float32", "tensor(double)": "float64",
            "tensor(float16)": "float16", "tensor(int64)": "int64"}.get(name, name)


def attach_metadata(source: str | Path, metadata: PolicyMetadata, out: str | Path) -> Path:
    """Write ``source`` to ``out`` with ``metadata`` under :data:`METADATA_KEY`.

    Existing bar keys are replaced; other exporters' keys are kept. A model whose weights
    are in external data is written with its weights in ``<out>.data`` beside ``out``.
    """
    import onnx
    from onnx.external_data_helper import uses_external_data

    source, out = Path(source), Path(out)
    model = onnx.load(str(source), load_external_data=True)
    skeleton = onnx.load(str(source), load_external_data=False)
    external = any(uses_external_data(t) for t in skeleton.graph.initializer)
    kept = [p for p in model.metadata_props if not p.key.startswith("bar.policy.v")]
    del model.metadata_props[:]
    model.metadata_props.extend(kept)
    entry = model.metadata_props.add()
    entry.key = METADATA_KEY
    entry.value = metadata.to_json()
    out.parent.mkdir(parents=True, exist_ok=True)
    if external:
        (out.parent / (out.name + ".data")).unlink(missing_ok=True)  # onnx appends otherwise
        onnx.save_model(model, str(out), save_as_external_data=True, all_tensors_to_one_file=True,
                        location=out.name + ".data", size_threshold=0)
    else:
        onnx.save_model(model, str(out))
    return out
