"""The robot file's ``policy_runner:`` section against the robot it is in.

The runner library (:mod:`bar.runtime.runner`) takes a :class:`RunnerTarget`, not the
robot file: :func:`runner_target` builds it from a loaded config. :func:`runner_problems`
is what ``bar validate`` says about the section, without starting a runner.
"""

from __future__ import annotations

from pathlib import Path

from bar.config.loaded import LoadedConfig
from bar.controllers.remote_policy import RemotePolicyParams
from bar.policy.errors import PolicyError
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.policy.runner_target import RunnerTarget, target_problems
from bar.policy.runners import RunnerRegistry, default_runner_registry


def runner_target(loaded: LoadedConfig, spec: PolicyRunnerSpec) -> RunnerTarget:
    """What a runner for ``spec`` drives on ``loaded``'s robot.

    Raises :class:`PolicyError` when ``spec.controller`` is not one of the file's
    bar/RemotePolicyControllers.
    """
    params = loaded.params.get(spec.controller)
    if not isinstance(params, RemotePolicyParams):
        kinds = sorted(n for n, p in loaded.params.items() if isinstance(p, RemotePolicyParams))
        raise PolicyError(f"policy_runner.controller {spec.controller!r} is not a "
                          f"bar/RemotePolicyController of {loaded.path.name} (those are: "
                          f"{kinds or 'none'})")
    return RunnerTarget(
        controller=spec.controller,
        joints=tuple(params.joints),
        stale_command_timeout_ms=params.stale_command_timeout_ms,
        update_rate=loaded.config.controller_manager.update_rate,
        limits=tuple(loaded.robot.joint_limits()),
        base_dir=loaded.path.parent,
        joint_state_topic=spec.joint_state_topic,
        imu_topic=spec.imu_topic,
    )


def resolve_policy(loaded: LoadedConfig, spec: PolicyRunnerSpec,
                   override: str | Path | None) -> Path:
    """The policy file: ``override`` (relative to the working directory) or the spec's."""
    if override is not None:
        return Path(override)
    if not spec.policy:
        raise PolicyError(f"{loaded.path}: policy_runner.policy is not set; give --policy "
                          "FILE.onnx")
    path = Path(spec.policy)
    return path if path.is_absolute() else loaded.path.parent / path


def runner_problems(loaded: LoadedConfig,
                    registry: RunnerRegistry | None = None) -> list[tuple[str, str]]:
    """(key under policy_runner, message) for ``bar validate``; no session is created."""
    from bar.policy.checks import prepare

    spec = loaded.config.policy_runner
    if spec is None:
        return []
    try:
        target = runner_target(loaded, spec)
    except PolicyError as exc:
        return [("controller", str(exc))]
    try:  # the schema knows the name; a plugin's class may still fail to load
        cls = (registry or default_runner_registry()).resolve(spec.type)
    except PolicyError as exc:
        return [("type", str(exc))]
    if not spec.policy:
        return []
    try:
        path = resolve_policy(loaded, spec, None)
        prepared = prepare(path, spec.inputs, target.base_dir)
    except PolicyError as exc:
        return [("policy", str(exc))]
    if problems := cls.spec_problems(spec):
        return problems
    return target_problems(target, path, prepared.reading)
