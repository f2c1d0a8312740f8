# The mode manager's statechart: which controller runs, and what makes it change.
# Transitions are the only way controllers change. `bar validate` checks this chart
# exhaustively; `bar diagram` draws it (docs/statechart.md).
statechart:
  name: mode_manager
  initial: zero_torque
  # An exception in any statechart callback sends the chart here (and is logged).
  error_state: damping

  states:
    zero_torque:
      controller: zero_torque_controller
      description: Startup default. Motors limp.
    damping:
      controller: damping_controller
      description: Compliant fail-safe. No stiffness, viscous damping.
    stiff:
      description: Every state with stiffness; one edge covers them all.
      initial: standby
      states:
        standby:
          controller: standby_controller
          description: Interpolate to the piano-ready pose, ramping gains.
        remote:
          controller: remote_policy_controller
          description: Execute MIT commands from the out-of-process policy runner.
        locomotion:
          controller: rl_policy_controller
          description: In-process policy.
    finished:
      final: true
      controller: damping_controller
      description: The run ends.

  transitions:
    # Operator intents (gamepad and trigger services).
    - {event: damp, source: zero_torque, target: damping}
    - {event: damp, source: stiff, target: damping}
    - {event: load, source: damping, target: standby, guard: safety_ok}
    - {event: start_remote, source: standby, target: remote, guard: standby_finished}
    - {event: start_locomotion, source: standby, target: locomotion, guard: standby_finished}
    - {event: quit, source: any, target: finished}

    # Safety: a non-OK SafetyStatus drops every stiff state to damping.
    - {event: safety_fault, source: stiff, target: damping, kind: safety}

    # Mirrors of the controller manager's fallback_controllers: the manager has already
    # switched; the chart follows it to where the robot really is.
    - {event: fallback, source: stiff, target: damping, kind: fallback}
    - {event: fallback, source: damping, target: zero_torque, kind: fallback}
