# bar_lite on real motors: the robot of bar_lite.yaml (same joints, limits and controllers)
# driven by MIT-mode CAN motors. `interface: virtual` runs simulated motors that answer as
# the firmware does, so `bar run configs/bar_lite_can.yaml` works on any machine; on the
# robot, change `interface` to socketcan (or pcan, slcan, gs_usb, ...) and check the ids,
# directions and zero offsets against `bar can scan`.
# Joints are listed in command order; every controller's vectors follow its `joints` list.
robot:
  name: bar_lite
  stiffness_limit: 300.0   # largest K_p accepted on any joint, N m/rad
  damping_limit: 5.0       # largest K_d accepted, N m s/rad: the motors' kd range is 0..5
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
  type: mit_can
  interface: virtual       # simulated motors; socketcan etc. on the robot
  bitrate: 1000000
  # 500 Hz × (command + reply) = 1,000 frames/s per motor; a 1 Mbit/s bus carries about
  # 8,000, so at most ~7 motors per bus: four buses of 5-6 motors each (60-75 % load).
  reply_timeout_ms: 30     # a motor silent this long is a fault (15 control periods)
  reply_window_ms: 1.0     # each tick waits at most this long for its replies
  simulation:
    can_timeout_ms: 200    # the simulated firmware's CAN watchdog; set the real motors' too
  # Hip and knee: DM10010L (±200 N m, ±25 rad/s). Hip yaw and waist: AK10-9 behind a 1.5:1
  # belt (joint ±97 N m, ±33 rad/s). Ankles: DM8009. Shoulders and elbows: AK70-10
  # (±25 N m). Wrists: DM8006. Damiao reply (master) ids are can_id + 0x10 (the default);
  # CubeMars motors reply on id 0 with their id in byte 0. Right-side pitch joints are
  # mounted mirrored (direction -1). zero_offset: each motor's reading at joint zero, rad.
  motors:
    # left leg
    - {joint: left_hip_pitch,       bus: can0, can_id: 0x01, model: DM10010L, direction:  1, zero_offset:  0.0421}
    - {joint: left_hip_roll,        bus: can0, can_id: 0x02, model: DM10010L, direction:  1, zero_offset: -0.1183}
    - {joint: left_hip_yaw,         bus: can0, can_id: 0x03, model: AK10-9,   direction:  1, zero_offset:  0.2650, gear_ratio: 1.5}
    - {joint: left_knee,            bus: can0, can_id: 0x04, model: DM10010L, direction:  1, zero_offset: -0.0537}
    - {joint: left_ankle_pitch,     bus: can0, can_id: 0x05, model: DM8009,   direction:  1, zero_offset:  0.3092}
    - {joint: left_ankle_roll,      bus: can0, can_id: 0x06, model: DM8009,   direction:  1, zero_offset: -0.0214}
    # right leg
    - {joint: right_hip_pitch,      bus: can1, can_id: 0x01, model: DM10010L, direction: -1, zero_offset: -0.0875}
    - {joint: right_hip_roll,       bus: can1, can_id: 0x02, model: DM10010L, direction:  1, zero_offset:  0.1420}
    - {joint: right_hip_yaw,        bus: can1, can_id: 0x03, model: AK10-9,   direction:  1, zero_offset: -0.3318, gear_ratio: 1.5}
    - {joint: right_knee,           bus: can1, can_id: 0x04, model: DM10010L, direction: -1, zero_offset:  0.0768}
    - {joint: right_ankle_pitch,    bus: can1, can_id: 0x05, model: DM8009,   direction: -1, zero_offset: -0.2546}
    - {joint: right_ankle_roll,     bus: can1, can_id: 0x06, model: DM8009,   direction:  1, zero_offset:  0.0139}
    # waist and left arm
    - {joint: waist_yaw,            bus: can2, can_id: 0x01, model: AK10-9,   direction:  1, zero_offset:  0.1904, gear_ratio: 1.5}
    - {joint: left_shoulder_pitch,  bus: can2, can_id: 0x02, model: AK70-10,  direction:  1, zero_offset: -0.4127}
    - {joint: left_shoulder_roll,   bus: can2, can_id: 0x03, model: AK70-10,  direction:  1, zero_offset:  0.0655}
    - {joint: left_shoulder_yaw,    bus: can2, can_id: 0x04, model: AK70-10,  direction:  1, zero_offset: -0.1530}
    - {joint: left_elbow,           bus: can2, can_id: 0x05, model: AK70-10,  direction:  1, zero_offset:  0.2281}
    - {joint: left_wrist_roll,      bus: can2, can_id: 0x06, model: DM8006,   direction:  1, zero_offset: -0.0392}
    # right arm
    - {joint: right_shoulder_pitch, bus: can3, can_id: 0x02, model: AK70-10,  direction: -1, zero_offset:  0.3764}
    - {joint: right_shoulder_roll,  bus: can3, can_id: 0x03, model: AK70-10,  direction:  1, zero_offset: -0.0871}
    - {joint: right_shoulder_yaw,   bus: can3, can_id: 0x04, model: AK70-10,  direction:  1, zero_offset:  0.1209}
    - {joint: right_elbow,          bus: can3, can_id: 0x05, model: AK70-10,  direction: -1, zero_offset: -0.2043}
    - {joint: right_wrist_roll,     bus: can3, can_id: 0x06, model: DM8006,   direction:  1, zero_offset:  0.0518}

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
        observation_dim: 0   # 0 → ConstantHoldPolicy: hold default_joint_position
        action_dim: 0

    remote_policy_controller:
      type: bar/RemotePolicyController
      fallback_controllers: [damping_controller]
      params:
        joints: *joints
        stale_command_policy: passive
        stale_command_timeout_ms: 100
