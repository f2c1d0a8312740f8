# bar_lite: the default robot. A 23-joint humanoid on a stand (configs/models/bar_lite.xml).
# Joints are listed in command order; every controller's vectors follow its `joints` list.
robot:
  name: bar_lite
  stiffness_limit: 300.0   # largest K_p accepted on any joint, N m/rad
  damping_limit: 20.0      # largest K_d accepted on any joint, N m s/rad
  joints:
    # name                                 position limits (rad)     rad/s          N m
    - {name: left_hip_pitch,       position_limits: [-2.5, 1.6],   velocity_limit: 20, effort_limit: 88}
    - {name: left_hip_roll,        position_limits: [-0.5, 2.5],   velocity_limit: 20, effort_limit: 88}
    - {name: left_hip_yaw,         position_limits: [-2.7, 2.7],   velocity_limit: 32, effort_limit: 88}
    - {name: left_knee,            position_limits: [-0.09, 2.8],  velocity_limit: 20, effort_limit: 139}
    - {name: left_ankle_pitch,     position_limits: [-0.87, 0.52], velocity_limit: 37, effort_limit: 50}
    - {name: left_ankle_roll,      position_limits: [-0.26, 0.26], velocity_limit: 37, effort_limit: 50}
    - {name: right_hip_pitch,      position_limits: [-2.5, 1.6],   velocity_limit: 20, effort_limit: 88}
    - {name: right_hip_roll,       position_limits: [-2.5, 0.5],   velocity_limit: 20, effort_limit: 88}
    - {name: right_hip_yaw,        position_limits: [-2.7, 2.7],   velocity_limit: 32, effort_limit: 88}
    - {name: right_knee,           position_limits: [-0.09, 2.8],  velocity_limit: 20, effort_limit: 139}
    - {name: right_ankle_pitch,    position_limits: [-0.87, 0.52], velocity_limit: 37, effort_limit: 50}
    - {name: right_ankle_roll,     position_limits: [-0.26, 0.26], velocity_limit: 37, effort_limit: 50}
    - {name: waist_yaw,            position_limits: [-2.6, 2.6],   velocity_limit: 32, effort_limit: 88}
    - {name: left_shoulder_pitch,  position_limits: [-3.0, 2.6],   velocity_limit: 37, effort_limit: 25}
    - {name: left_shoulder_roll,   position_limits: [-1.5, 2.2],   velocity_limit: 37, effort_limit: 25}
    - {name: left_shoulder_yaw,    position_limits: [-2.6, 2.6],   velocity_limit: 37, effort_limit: 25}
    - {name: left_elbow,           position_limits: [-0.2, 2.4],   velocity_limit: 37, effort_limit: 25}
    - {name: left_wrist_roll,      position_limits: [-1.9, 1.9],   velocity_limit: 37, effort_limit: 25}
    - {name: right_shoulder_pitch, position_limits: [-3.0, 2.6],   velocity_limit: 37, effort_limit: 25}
    - {name: right_shoulder_roll,  position_limits: [-2.2, 1.5],   velocity_limit: 37, effort_limit: 25}
    - {name: right_shoulder_yaw,   position_limits: [-2.6, 2.6],   velocity_limit: 37, effort_limit: 25}
    - {name: right_elbow,          position_limits: [-0.2, 2.4],   velocity_limit: 37, effort_limit: 25}
    - {name: right_wrist_roll,     position_limits: [-1.9, 1.9],   velocity_limit: 37, effort_limit: 25}

hardware:
  type: mujoco
  model: models/bar_lite.xml   # relative to this file
  base: fixed                  # on its stand; `floating` adds a free joint to the pelvis
  # A simulated gantry for the floating variant: holds the pelvis where it starts until a
  # script entry (T:release) or a state in release_on_states lets go. On the stand (fixed)
  # there is nothing to hold and it is ignored.
  support: {type: weld, release_on_states: []}

controller_manager:
  update_rate: 500
  controllers:
    joint_state_broadcaster:
      type: bar/JointStateBroadcaster

    zero_torque_controller:
      type: bar/ZeroTorqueController
      params:
        joints: &joints [
          left_hip_pitch, left_hip_roll, left_hip_yaw, left_knee, left_ankle_pitch, left_ankle_roll,
          right_hip_pitch, right_hip_roll, right_hip_yaw, right_knee, right_ankle_pitch, right_ankle_roll,
          waist_yaw,
          left_shoulder_pitch, left_shoulder_roll, left_shoulder_yaw, left_elbow, left_wrist_roll,
          right_shoulder_pitch, right_shoulder_roll, right_shoulder_yaw, right_elbow, right_wrist_roll]

    damping_controller:
      type: bar/DampingController
      fallback_controllers: [zero_torque_controller]
      params:
        joints: *joints
        #          left leg                  right leg                 waist  left arm            right arm
        damping: [3, 3, 3, 3, 1.5, 1.5,     3, 3, 3, 3, 1.5, 1.5,     3,     1, 1, 1, 1, 0.5,     1, 1, 1, 1, 0.5]

    standby_controller:
      type: bar/StandbyController
      fallback_controllers: [damping_controller]
      params:
        joints: *joints
        target_stiffness: [100, 100, 80, 120, 40, 40,  100, 100, 80, 120, 40, 40,  100,  80, 60, 40, 50, 15,  80, 60, 40, 50, 15]
        target_damping:   [4, 4, 3, 5, 2, 2,           4, 4, 3, 5, 2, 2,           4,    2, 2, 1.5, 1.5, 0.5,  2, 2, 1.5, 1.5, 0.5]
        segment_durations: [2.0, 2.0]
        # The zero pose: where the robot starts on its stand.
        pose_segment_0: [0, 0, 0, 0, 0, 0,  0, 0, 0, 0, 0, 0,  0,  0, 0, 0, 0, 0,  0, 0, 0, 0, 0]
        # Piano-ready: arms forward, shoulders rolled outward, elbows bent in, wrists relaxed;
        # mirror-symmetric (roll and yaw change sign from left to right, pitch does not).
        pose_segment_1: [0, 0, 0, 0, 0, 0,  0, 0, 0, 0, 0, 0,  0,  -0.6, 0.25, 0, 1.2, 0.2,  -0.6, -0.25, 0, 1.2, -0.2]

    rl_policy_controller:
      type: bar/RLPolicyController
      fallback_controllers: [damping_controller]
      params:
        joints: *joints
        default_joint_position: [0, 0, 0, 0, 0, 0,  0, 0, 0, 0, 0, 0,  0,  -0.6, 0.25, 0, 1.2, 0.2,  -0.6, -0.25, 0, 1.2, -0.2]
        action_scale: [0.25, 0.25, 0.25, 0.25, 0.25, 0.25,  0.25, 0.25, 0.25, 0.25, 0.25, 0.25,  0.25,  0.25, 0.25, 0.25, 0.25, 0.25,  0.25, 0.25, 0.25, 0.25, 0.25]
        stiffness: [100, 100, 80, 120, 40, 40,  100, 100, 80, 120, 40, 40,  100,  80, 60, 40, 50, 15,  80, 60, 40, 50, 15]
        damping:   [4, 4, 3, 5, 2, 2,           4, 4, 3, 5, 2, 2,           4,    2, 2, 1.5, 1.5, 0.5,  2, 2, 1.5, 1.5, 0.5]
        # The demo policy (configs/policies/demo_arm_swing.onnx, built by
        # scripts/build_demo_policy.py; NOT learned): swings the arms. Set both dims to 0
        # and drop `policy` for the seed's ConstantHoldPolicy (hold default_joint_position).
        policy: policies/demo_arm_swing.onnx
        observation_dim: 48  # phase_clock 2 + joint_position 23 + joint_velocity 23
        action_dim: 23

    remote_policy_controller:
      type: bar/RemotePolicyController
      fallback_controllers: [damping_controller]
      params:
        joints: *joints
        stale_command_policy: passive
        stale_command_timeout_ms: 100

# The out-of-process tier: `bar policy run configs/bar_lite.yaml` steps this policy and
# publishes MITCommand to remote_policy_controller over the transport below.
policy_runner:
  policy: policies/demo_arm_swing.onnx
  controller: remote_policy_controller

# Zenoh: loopback only by default. To run the policy on another machine, listen on an
# address it can reach (e.g. tcp/0.0.0.0:7448) and pass --connect tcp/ROBOT:7448 there.
transport:
  listen: [tcp/127.0.0.1:7448]
