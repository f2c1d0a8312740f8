# bar_lite's controllers as a ROS 2 parameter file, in the form ros2_control's spawner reads.
# The same controllers as configs/bar_lite.yaml; a robot file uses this one with
#   controller_manager:
#     ros2_parameters: bar_lite_controllers.yaml
# and `bar validate configs/bar_lite_controllers.yaml` checks it on its own (without a robot,
# so joint names and joint limits are checked only when it is used from a robot file).
#
# Written as ROS 2 reads parameters: no YAML anchors, and every float64[] written with
# decimals (ROS 2 refuses arrays that mix integers and doubles).
# Joint order, here and in every vector below (23 joints):
#   left leg:   left_hip_pitch, left_hip_roll, left_hip_yaw, left_knee, left_ankle_pitch, left_ankle_roll
#   right leg:  right_hip_pitch, right_hip_roll, right_hip_yaw, right_knee, right_ankle_pitch, right_ankle_roll
#   waist:      waist_yaw
#   left arm:   left_shoulder_pitch, left_shoulder_roll, left_shoulder_yaw, left_elbow, left_wrist_roll
#   right arm:  right_shoulder_pitch, right_shoulder_roll, right_shoulder_yaw, right_elbow, right_wrist_roll

controller_manager:
  ros__parameters:
    update_rate: 500  # Hz

    joint_state_broadcaster:
      type: bar/JointStateBroadcaster

    zero_torque_controller:
      type: bar/ZeroTorqueController

    damping_controller:
      type: bar/DampingController
      fallback_controllers: ["zero_torque_controller"]

    standby_controller:
      type: bar/StandbyController
      fallback_controllers: ["damping_controller"]

    rl_policy_controller:
      type: bar/RLPolicyController
      fallback_controllers: ["damping_controller"]

    remote_policy_controller:
      type: bar/RemotePolicyController
      fallback_controllers: ["damping_controller"]

zero_torque_controller:
  ros__parameters:
    joints:
      - left_hip_pitch
      - left_hip_roll
      - left_hip_yaw
      - left_knee
      - left_ankle_pitch
      - left_ankle_roll
      - right_hip_pitch
      - right_hip_roll
      - right_hip_yaw
      - right_knee
      - right_ankle_pitch
      - right_ankle_roll
      - waist_yaw
      - left_shoulder_pitch
      - left_shoulder_roll
      - left_shoulder_yaw
      - left_elbow
      - left_wrist_roll
      - right_shoulder_pitch
      - right_shoulder_roll
      - right_shoulder_yaw
      - right_elbow
      - right_wrist_roll

damping_controller:
  ros__parameters:
    joints:
      - left_hip_pitch
      - left_hip_roll
      - left_hip_yaw
      - left_knee
      - left_ankle_pitch
      - left_ankle_roll
      - right_hip_pitch
      - right_hip_roll
      - right_hip_yaw
      - right_knee
      - right_ankle_pitch
      - right_ankle_roll
      - waist_yaw
      - left_shoulder_pitch
      - left_shoulder_roll
      - left_shoulder_yaw
      - left_elbow
      - left_wrist_roll
      - right_shoulder_pitch
      - right_shoulder_roll
      - right_shoulder_yaw
      - right_elbow
      - right_wrist_roll
    #          left leg                              right leg                             waist  left arm                   right arm
    damping: [3.0, 3.0, 3.0, 3.0, 1.5, 1.5,         3.0, 3.0, 3.0, 3.0, 1.5, 1.5,         3.0,   1.0, 1.0, 1.0, 1.0, 0.5,   1.0, 1.0, 1.0, 1.0, 0.5]

standby_controller:
  ros__parameters:
    joints:
      - left_hip_pitch
      - left_hip_roll
      - left_hip_yaw
      - left_knee
      - left_ankle_pitch
      - left_ankle_roll
      - right_hip_pitch
      - right_hip_roll
      - right_hip_yaw
      - right_knee
      - right_ankle_pitch
      - right_ankle_roll
      - waist_yaw
      - left_shoulder_pitch
      - left_shoulder_roll
      - left_shoulder_yaw
      - left_elbow
      - left_wrist_roll
      - right_shoulder_pitch
      - right_shoulder_roll
      - right_shoulder_yaw
      - right_elbow
      - right_wrist_roll
    target_stiffness: [100.0, 100.0, 80.0, 120.0, 40.0, 40.0,  100.0, 100.0, 80.0, 120.0, 40.0, 40.0,  100.0,  80.0, 60.0, 40.0, 50.0, 15.0,  80.0, 60.0, 40.0, 50.0, 15.0]
    target_damping:   [4.0, 4.0, 3.0, 5.0, 2.0, 2.0,        4.0, 4.0, 3.0, 5.0, 2.0, 2.0,        4.0,    2.0, 2.0, 1.5, 1.5, 0.5,       2.0, 2.0, 1.5, 1.5, 0.5]
    segment_durations: [2.0, 2.0]
    # The zero pose: where the robot starts on its stand.
    pose_segment_0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0, 0.0, 0.0,  0.0,  0.0, 0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0, 0.0]
    # Piano-ready: arms forward, shoulders rolled outward, elbows bent in, wrists relaxed;
    # mirror-symmetric (roll and yaw change sign from left to right, pitch does not).
    pose_segment_1: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0, 0.0, 0.0,  0.0,  -0.6, 0.25, 0.0, 1.2, 0.2,  -0.6, -0.25, 0.0, 1.2, -0.2]

rl_policy_controller:
  ros__parameters:
    joints:
      - left_hip_pitch
      - left_hip_roll
      - left_hip_yaw
      - left_knee
      - left_ankle_pitch
      - left_ankle_roll
      - right_hip_pitch
      - right_hip_roll
      - right_hip_yaw
      - right_knee
      - right_ankle_pitch
      - right_ankle_roll
      - waist_yaw
      - left_shoulder_pitch
      - left_shoulder_roll
      - left_shoulder_yaw
      - left_elbow
      - left_wrist_roll
      - right_shoulder_pitch
      - right_shoulder_roll
      - right_shoulder_yaw
      - right_elbow
      - right_wrist_roll
    default_joint_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0, 0.0, 0.0,  0.0,  -0.6, 0.25, 0.0, 1.2, 0.2,  -0.6, -0.25, 0.0, 1.2, -0.2]
    action_scale: [0.25, 0.25, 0.25, 0.25, 0.25, 0.25,  0.25, 0.25, 0.25, 0.25, 0.25, 0.25,  0.25,  0.25, 0.25, 0.25, 0.25, 0.25,  0.25, 0.25, 0.25, 0.25, 0.25]
    stiffness: [100.0, 100.0, 80.0, 120.0, 40.0, 40.0,  100.0, 100.0, 80.0, 120.0, 40.0, 40.0,  100.0,  80.0, 60.0, 40.0, 50.0, 15.0,  80.0, 60.0, 40.0, 50.0, 15.0]
    damping:   [4.0, 4.0, 3.0, 5.0, 2.0, 2.0,        4.0, 4.0, 3.0, 5.0, 2.0, 2.0,        4.0,    2.0, 2.0, 1.5, 1.5, 0.5,       2.0, 2.0, 1.5, 1.5, 0.5]
    # bar's demo policy (NOT learned; scripts/build_demo_policy.py), relative to the robot
    # file; dims 0 and no policy → ConstantHoldPolicy: hold default_joint_position.
    policy: policies/demo_arm_swing.onnx
    observation_dim: 48
    action_dim: 23
    imu_topic: /imu/data

remote_policy_controller:
  ros__parameters:
    joints:
      - left_hip_pitch
      - left_hip_roll
      - left_hip_yaw
      - left_knee
      - left_ankle_pitch
      - left_ankle_roll
      - right_hip_pitch
      - right_hip_roll
      - right_hip_yaw
      - right_knee
      - right_ankle_pitch
      - right_ankle_roll
      - waist_yaw
      - left_shoulder_pitch
      - left_shoulder_roll
      - left_shoulder_yaw
      - left_elbow
      - left_wrist_roll
      - right_shoulder_pitch
      - right_shoulder_roll
      - right_shoulder_yaw
      - right_elbow
      - right_wrist_roll
    stale_command_policy: passive  # passive or hold
    stale_command_timeout_ms: 100
