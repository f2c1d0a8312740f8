"""The policy runners: the application that steps a policy outside the stack's process.

* :mod:`bar.runtime.runner.policy` — ``bar/PolicyRunner``, stepping an ONNX policy on the
  stack's joint states and publishing MITCommand to a RemotePolicyController;
* :mod:`bar.runtime.runner.piano` — ``bar/PianoPolicyRunner``, which also scores key presses;
* :mod:`bar.runtime.runner.make` — :func:`make_runner`, from a loaded robot file.

A runner knows the robot only through a :class:`~bar.policy.runner_target.RunnerTarget`;
runner types are looked up by name in :mod:`bar.policy.runners` (entry-point group
``bar.runners``), so a new type needs no edit here.
"""

from bar.runtime.runner.make import make_runner, runner_class
from bar.runtime.runner.policy import PolicyRunner, RunnerStats, alive_name

__all__ = ["PolicyRunner", "RunnerStats", "alive_name", "make_runner", "runner_class"]
