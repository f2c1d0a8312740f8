"""The session wrapper, external data, attach, and policies whose shapes do not fit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bar.policy.engine import PolicyEngine, load_metadata
from bar.policy.errors import PolicyError
from bar.policy.metadata import METADATA_KEY
from bar.policy.onnx_model import OnnxPolicyModel, attach_metadata, graph_signature
from bar.policy.policy_file import read_metadata

from .policy_files import JOINTS, N, bar_policy, linear, metadata, save


def test_session_uses_one_intra_op_thread(tmp_path: Path) -> None:
    model = OnnxPolicyModel(bar_policy(tmp_path / "p.onnx"))
    options = model.session.get_session_options()
    assert options.intra_op_num_threads == 1
    assert options.inter_op_num_threads == 1


def test_external_data_policy_loads_and_runs(tmp_path: Path) -> None:
    path = bar_policy(tmp_path / "ext.onnx", external=True)
    assert (tmp_path / "ext.onnx.data").stat().st_size > 0
    reading = load_metadata(path)
    assert reading.metadata is not None
    engine = PolicyEngine(reading.metadata, OnnxPolicyModel(path), JOINTS)
    engine.set_state(np.array([0.3, -0.6, 0.25, 1.0]), np.zeros(N))
    target = engine.step(0.0)
    assert target is not None
    # actions = 0.5 (q - q_default) = [0.1, 0, 0, -0.1]; position = q0 + scale * a
    np.testing.assert_allclose(target, [0.1 + 0.025, -0.6, 0.25, 1.2 - 0.1], atol=1e-6)


def test_external_data_missing_is_a_clear_error(tmp_path: Path) -> None:
    path = bar_policy(tmp_path / "ext.onnx", external=True)
    (tmp_path / "ext.onnx.data").unlink()
    with pytest.raises(PolicyError, match="onnxruntime cannot load"):
        OnnxPolicyModel(path)


def test_outputs_that_do_not_match_the_joints_are_refused(tmp_path: Path) -> None:
    meta = metadata()
    model = linear(np.zeros((2 * N, N + 2)), props={METADATA_KEY: meta.to_json()})
    path = save(model, tmp_path / "wide.onnx")
    with pytest.raises(PolicyError, match="output actions gives 6 actions; the metadata names 4"):
        PolicyEngine(meta, OnnxPolicyModel(path), JOINTS)


def test_input_that_does_not_match_the_terms_is_refused(tmp_path: Path) -> None:
    meta = metadata()
    path = save(linear(np.zeros((7, N)), props={METADATA_KEY: meta.to_json()}),
                tmp_path / "p.onnx")
    with pytest.raises(PolicyError, match="input obs takes 7 values; the observation terms pack 8"):
        PolicyEngine(meta, OnnxPolicyModel(path), JOINTS)


def test_graph_signature_reads_no_weights(tmp_path: Path) -> None:
    path = bar_policy(tmp_path / "ext.onnx", external=True)
    (tmp_path / "ext.onnx.data").unlink()  # not needed for the signature
    inputs, outputs = graph_signature(path)
    assert [str(i) for i in inputs] == ["obs: float32[batch, 8]"]
    assert [str(o) for o in outputs] == ["actions: float32[batch, 4]"]


@pytest.mark.parametrize("external", [False, True])
def test_attach_writes_the_schema_and_keeps_other_keys(tmp_path: Path, external: bool) -> None:
    plain = save(linear(0.5 * np.eye(2 * N, N), props={"joint_names": "x", "producer": "me"}),
                 tmp_path / "in.onnx", external=external)
    meta = metadata(description="attached")
    out = attach_metadata(plain, meta, tmp_path / "sub" / "out.onnx")
    reading = read_metadata(out)
    assert reading.source == METADATA_KEY and reading.metadata == meta
    assert reading.props["producer"] == "me"
    assert (tmp_path / "sub" / "out.onnx.data").exists() == external
    engine = PolicyEngine(meta, OnnxPolicyModel(out), JOINTS)
    assert engine.step(0.0) is not None
    # attaching again replaces, never duplicates, the bar key
    again = attach_metadata(out, metadata(description="twice"), tmp_path / "sub" / "out.onnx")
    props = read_metadata(again).props
    assert [k for k in props if k.startswith("bar.policy")] == [METADATA_KEY]
    assert read_metadata(again).metadata is not None


def test_nan_action_is_not_mapped(tmp_path: Path) -> None:
    meta = metadata()
    path = bar_policy(tmp_path / "p.onnx", meta, bias=[0.0, float("nan"), 0.0, 0.0])
    engine = PolicyEngine(meta, OnnxPolicyModel(path), JOINTS)
    before = engine.target_position.copy()
    assert engine.step(0.0) is None
    assert engine.non_finite == 1
    np.testing.assert_array_equal(engine.target_position, before)
    assert np.isfinite(engine.action).all()  # the last action stays the last finite one
