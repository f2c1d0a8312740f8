<!--
  bar_lite: a small (~1.2 m, ~31 kg) 23-DoF humanoid for the "bar" framework.
  Written from scratch; primitive geometry only (capsules, boxes, one sphere).

  Conventions
    * x forward, y left, z up. Left limbs sit at +y, right limbs at -y; the model is
      mirror-symmetric about the x-z (sagittal) plane.
    * Every body frame is aligned with the world frame in the zero pose, so joint
      axes read directly in world terms: pitch/knee/elbow = y, roll = x, yaw = z.
      Left/right share the same axis; roll and yaw ranges are mirrored
      (left [a, b] -> right [-b, -a]), pitch/knee/elbow ranges are identical.
    * Zero pose = standing straight: legs vertical, arms hanging at the sides.
      Exceptions, so that the arm moves like an arm from its hanging zero pose: the
      elbow turns about -y (positive = flexion, forearm forward and up) and wrist_roll
      turns about the forearm (z in the zero pose).
    * The order of joints in the kinematic tree (depth-first) IS the command order:
      left leg (6), right leg (6), waist_yaw, left arm (5), right arm (5).
    * Base: the pelvis is welded to the world (fixed base, hanging on a visual-only
      stand) with the feet ~5 cm above the floor. The free-floating variant is made in
      code: spec = mujoco.MjSpec.from_file(path); spec.body("pelvis").add_freejoint().
    * Actuators are plain torque motors (gear 1); the framework computes the
      MIT-style PD + feedforward law itself and writes joint torque to ctrl.
-->
<mujoco model="bar_lite">
  <compiler angle="radian" autolimits="true"/>

  <!-- 1 kHz physics; implicitfast treats joint damping implicitly, which keeps the
       light distal links (hands, ankle link) stable at this step size. -->
  <option timestep="0.001" integrator="implicitfast"/>

  <statistic center="0 0 0.6" extent="1.0"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="140" elevation="-20"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
    <material name="shell" rgba="0.85 0.85 0.88 1"/>
    <material name="dark" rgba="0.2 0.2 0.22 1"/>
    <material name="stand" rgba="0.4 0.4 0.4 0.5"/>
  </asset>

  <default>
    <default class="bar_lite">
      <!-- Joint dynamics of a quasi-direct-drive actuator (low-ratio planetary, ~6-20:1).
           armature = reflected rotor inertia J_rotor * N^2; damping/frictionloss model
           the back-driven gearbox and bearing losses. Per-group values below. -->
      <joint type="hinge" damping="0.5" armature="0.01" frictionloss="0.1"/>
      <!-- Collision geoms: contype=1, conaffinity=0 => they collide with the floor
           (conaffinity=1) but NOT with each other. The few robot-robot contacts that
           matter (leg against leg) are listed explicitly in <contact>. -->
      <geom contype="1" conaffinity="0" condim="3" friction="0.9 0.02 0.001"
            material="shell"/>
      <motor gear="1" ctrllimited="true"/>
      <site group="3" rgba="1 0.2 0.2 1" size="0.01"/>

      <!-- Hip pitch/roll: largest actuator (88 N m) with a big rotor. -->
      <default class="hip">
        <joint armature="0.04" damping="0.8"/>
      </default>
      <!-- Hip yaw: same motor family, smaller reflected inertia. -->
      <default class="hip_yaw">
        <joint armature="0.025" damping="0.8"/>
      </default>
      <!-- Knee: highest torque (139 N m) -> highest gear ratio -> largest armature. -->
      <default class="knee">
        <joint armature="0.05" damping="1.0"/>
      </default>
      <!-- Ankle: 50 N m motor (in a real robot usually behind a linkage). -->
      <default class="ankle">
        <joint armature="0.02" damping="0.5"/>
      </default>
      <default class="waist">
        <joint armature="0.03" damping="0.8"/>
      </default>
      <!-- Arm: small 25 N m motors. -->
      <default class="arm">
        <joint armature="0.015" damping="0.4"/>
      </default>
      <default class="forearm">
        <joint armature="0.01" damping="0.3"/>
      </default>
      <default class="foot">
        <geom type="box" friction="1.0 0.02 0.001" material="dark"/>
      </default>
      <!-- Visual-only geoms (no collision, no mass). -->
      <default class="visual">
        <geom contype="0" conaffinity="0" density="0" group="1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"
          contype="1" conaffinity="1" condim="3"/>

    <!-- Visual-only stand behind the robot (the pelvis itself is welded to the world
         below). Remove it for the floating variant with spec.delete(spec.body("stand")). -->
    <body name="stand" childclass="visual">
      <geom name="stand_base" type="box" pos="-0.35 0 0.01" size="0.15 0.15 0.01" material="stand"/>
      <geom name="stand_post" type="capsule" fromto="-0.35 0 0.02 -0.35 0 0.80" size="0.02" material="stand"/>
      <geom name="stand_arm" type="capsule" fromto="-0.35 0 0.80 -0.06 0 0.80" size="0.02" material="stand"/>
    </body>

    <!-- Pelvis at z = 0.775: leg length from the pelvis origin to the sole is 0.725 m
         (0.06 hip offset + 0.05 hip linkage + 0.28 thigh + 0.28 shank + 0.055 ankle to
         sole), so the soles hang 5 cm above the floor. -->
    <body name="pelvis" pos="0 0 0.775" childclass="bar_lite">
      <inertial pos="0 0 -0.01" mass="3.5" diaginertia="0.0146 0.0071 0.0159"/>
      <geom name="pelvis" type="box" pos="0 0 -0.01" size="0.06 0.10 0.05"/>
      <site name="imu" pos="0 0 0"/>

      <!-- ============================ left leg ============================ -->
      <body name="left_hip_pitch_link" pos="0 0.07 -0.06">
        <inertial pos="0 0.01 0" mass="1.0" diaginertia="0.0007 0.0008 0.0007"/>
        <joint name="left_hip_pitch" class="hip" axis="0 1 0"
               limited="true" range="-2.5 1.6" actuatorfrcrange="-88 88"/>
        <geom name="left_hip_pitch" type="capsule" fromto="0 -0.02 0 0 0.03 0" size="0.04" material="dark"/>
        <body name="left_hip_roll_link" pos="0 0.03 0">
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.0006 0.00084 0.00084"/>
          <joint name="left_hip_roll" class="hip" axis="1 0 0"
                 limited="true" range="-0.5 2.5" actuatorfrcrange="-88 88"/>
          <geom name="left_hip_roll" type="capsule" fromto="-0.04 0 0 0.04 0 0" size="0.035" material="dark"/>
          <body name="left_hip_yaw_link" pos="0 0 -0.05">
            <inertial pos="0 0 -0.12" mass="3.0" diaginertia="0.0215 0.0215 0.00375"/>
            <joint name="left_hip_yaw" class="hip_yaw" axis="0 0 1"
                   limited="true" range="-2.7 2.7" actuatorfrcrange="-88 88"/>
            <geom name="left_thigh" type="capsule" fromto="0 0 -0.02 0 0 -0.24" size="0.045"/>
            <body name="left_knee_link" pos="0 0 -0.28">
              <inertial pos="0 0 -0.12" mass="1.8" diaginertia="0.0125 0.0125 0.00144"/>
              <joint name="left_knee" class="knee" axis="0 1 0"
                     limited="true" range="-0.09 2.8" actuatorfrcrange="-139 139"/>
              <geom name="left_shank" type="capsule" fromto="0 0 -0.03 0 0 -0.245" size="0.038"/>
              <body name="left_ankle_pitch_link" pos="0 0 -0.28">
                <!-- Small cross link between the two ankle axes; no geometry. -->
                <inertial pos="0 0 0" mass="0.1" diaginertia="2.5e-5 2.5e-5 2.5e-5"/>
                <joint name="left_ankle_pitch" class="ankle" axis="0 1 0"
                       limited="true" range="-0.87 0.52" actuatorfrcrange="-50 50"/>
                <body name="left_ankle_roll_link" pos="0 0 0">
                  <inertial pos="0.03 0 -0.035" mass="0.6" diaginertia="0.0004 0.00208 0.00232"/>
                  <joint name="left_ankle_roll" class="ankle" axis="1 0 0"
                         limited="true" range="-0.26 0.26" actuatorfrcrange="-50 50"/>
                  <!-- Sole at z = -0.055 below the ankle axes. -->
                  <geom name="left_foot" class="foot" pos="0.03 0 -0.035" size="0.10 0.04 0.02"/>
                  <site name="left_foot" pos="0.03 0 -0.055"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- ============================ right leg =========================== -->
      <body name="right_hip_pitch_link" pos="0 -0.07 -0.06">
        <inertial pos="0 -0.01 0" mass="1.0" diaginertia="0.0007 0.0008 0.0007"/>
        <joint name="right_hip_pitch" class="hip" axis="0 1 0"
               limited="true" range="-2.5 1.6" actuatorfrcrange="-88 88"/>
        <geom name="right_hip_pitch" type="capsule" fromto="0 0.02 0 0 -0.03 0" size="0.04" material="dark"/>
        <body name="right_hip_roll_link" pos="0 -0.03 0">
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.0006 0.00084 0.00084"/>
          <joint name="right_hip_roll" class="hip" axis="1 0 0"
                 limited="true" range="-2.5 0.5" actuatorfrcrange="-88 88"/>
          <geom name="right_hip_roll" type="capsule" fromto="-0.04 0 0 0.04 0 0" size="0.035" material="dark"/>
          <body name="right_hip_yaw_link" pos="0 0 -0.05">
            <inertial pos="0 0 -0.12" mass="3.0" diaginertia="0.0215 0.0215 0.00375"/>
            <joint name="right_hip_yaw" class="hip_yaw" axis="0 0 1"
                   limited="true" range="-2.7 2.7" actuatorfrcrange="-88 88"/>
            <geom name="right_thigh" type="capsule" fromto="0 0 -0.02 0 0 -0.24" size="0.045"/>
            <body name="right_knee_link" pos="0 0 -0.28">
              <inertial pos="0 0 -0.12" mass="1.8" diaginertia="0.0125 0.0125 0.00144"/>
              <joint name="right_knee" class="knee" axis="0 1 0"
                     limited="true" range="-0.09 2.8" actuatorfrcrange="-139 139"/>
              <geom name="right_shank" type="capsule" fromto="0 0 -0.03 0 0 -0.245" size="0.038"/>
              <body name="right_ankle_pitch_link" pos="0 0 -0.28">
                <inertial pos="0 0 0" mass="0.1" diaginertia="2.5e-5 2.5e-5 2.5e-5"/>
                <joint name="right_ankle_pitch" class="ankle" axis="0 1 0"
                       limited="true" range="-0.87 0.52" actuatorfrcrange="-50 50"/>
                <body name="right_ankle_roll_link" pos="0 0 0">
                  <inertial pos="0.03 0 -0.035" mass="0.6" diaginertia="0.0004 0.00208 0.00232"/>
                  <joint name="right_ankle_roll" class="ankle" axis="1 0 0"
                         limited="true" range="-0.26 0.26" actuatorfrcrange="-50 50"/>
                  <geom name="right_foot" class="foot" pos="0.03 0 -0.035" size="0.10 0.04 0.02"/>
                  <site name="right_foot" pos="0.03 0 -0.055"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- ========================= torso (waist) ========================== -->
      <body name="torso" pos="0 0 0.05">
        <!-- Torso + head lumped: 7 kg, CoM 0.2 m above the waist axis. -->
        <inertial pos="0 0 0.2" mass="7.0" diaginertia="0.1216 0.1048 0.0397"/>
        <joint name="waist_yaw" class="waist" axis="0 0 1"
               limited="true" range="-2.6 2.6" actuatorfrcrange="-88 88"/>
        <geom name="torso" type="box" pos="0 0 0.17" size="0.07 0.11 0.14"/>
        <geom name="head" type="sphere" pos="0 0 0.38" size="0.07" material="dark"/>

        <!-- ============================ left arm ============================ -->
        <body name="left_shoulder_pitch_link" pos="0 0.13 0.28">
          <inertial pos="0 0.01 0" mass="0.5" diaginertia="0.00026 0.00031 0.00026"/>
          <joint name="left_shoulder_pitch" class="arm" axis="0 1 0"
                 limited="true" range="-3.0 2.6" actuatorfrcrange="-25 25"/>
          <geom name="left_shoulder_pitch" type="capsule" fromto="0 -0.02 0 0 0.03 0" size="0.035" material="dark"/>
          <body name="left_shoulder_roll_link" pos="0 0.04 0">
            <inertial pos="0 0 0" mass="0.5" diaginertia="0.000225 0.00026 0.00026"/>
            <joint name="left_shoulder_roll" class="arm" axis="1 0 0"
                   limited="true" range="-1.5 2.2" actuatorfrcrange="-25 25"/>
            <geom name="left_shoulder_roll" type="capsule" fromto="-0.03 0 0 0.03 0 0" size="0.03" material="dark"/>
            <body name="left_shoulder_yaw_link" pos="0 0 -0.04">
              <inertial pos="0 0 -0.09" mass="1.0" diaginertia="0.003 0.003 0.0006"/>
              <joint name="left_shoulder_yaw" class="arm" axis="0 0 1"
                     limited="true" range="-2.6 2.6" actuatorfrcrange="-25 25"/>
              <geom name="left_upper_arm" type="capsule" fromto="0 0 -0.01 0 0 -0.17" size="0.035"/>
              <body name="left_elbow_link" pos="0 0 -0.2">
                <inertial pos="0 0 -0.08" mass="0.6" diaginertia="0.0014 0.0014 0.00027"/>
                <joint name="left_elbow" class="forearm" axis="0 -1 0"
                       limited="true" range="-0.2 2.4" actuatorfrcrange="-25 25"/>
                <geom name="left_forearm" type="capsule" fromto="0 0 -0.02 0 0 -0.15" size="0.03"/>
                <body name="left_wrist_roll_link" pos="0 0 -0.17">
                  <inertial pos="0 0 -0.045" mass="0.3" diaginertia="0.000225 0.00036 0.00018"/>
                  <joint name="left_wrist_roll" class="forearm" axis="0 0 1"
                         limited="true" range="-1.9 1.9" actuatorfrcrange="-25 25"/>
                  <geom name="left_hand" type="box" pos="0 0 -0.045" size="0.04 0.015 0.045" material="dark"/>
                </body>
              </body>
            </body>
          </body>
        </body>

        <!-- ============================ right arm =========================== -->
        <body name="right_shoulder_pitch_link" pos="0 -0.13 0.28">
          <inertial pos="0 -0.01 0" mass="0.5" diaginertia="0.00026 0.00031 0.00026"/>
          <joint name="right_shoulder_pitch" class="arm" axis="0 1 0"
                 limited="true" range="-3.0 2.6" actuatorfrcrange="-25 25"/>
          <geom name="right_shoulder_pitch" type="capsule" fromto="0 0.02 0 0 -0.03 0" size="0.035" material="dark"/>
          <body name="right_shoulder_roll_link" pos="0 -0.04 0">
            <inertial pos="0 0 0" mass="0.5" diaginertia="0.000225 0.00026 0.00026"/>
            <joint name="right_shoulder_roll" class="arm" axis="1 0 0"
                   limited="true" range="-2.2 1.5" actuatorfrcrange="-25 25"/>
            <geom name="right_shoulder_roll" type="capsule" fromto="-0.03 0 0 0.03 0 0" size="0.03" material="dark"/>
            <body name="right_shoulder_yaw_link" pos="0 0 -0.04">
              <inertial pos="0 0 -0.09" mass="1.0" diaginertia="0.003 0.003 0.0006"/>
              <joint name="right_shoulder_yaw" class="arm" axis="0 0 1"
                     limited="true" range="-2.6 2.6" actuatorfrcrange="-25 25"/>
              <geom name="right_upper_arm" type="capsule" fromto="0 0 -0.01 0 0 -0.17" size="0.035"/>
              <body name="right_elbow_link" pos="0 0 -0.2">
                <inertial pos="0 0 -0.08" mass="0.6" diaginertia="0.0014 0.0014 0.00027"/>
                <joint name="right_elbow" class="forearm" axis="0 -1 0"
                       limited="true" range="-0.2 2.4" actuatorfrcrange="-25 25"/>
                <geom name="right_forearm" type="capsule" fromto="0 0 -0.02 0 0 -0.15" size="0.03"/>
                <body name="right_wrist_roll_link" pos="0 0 -0.17">
                  <inertial pos="0 0 -0.045" mass="0.3" diaginertia="0.000225 0.00036 0.00018"/>
                  <joint name="right_wrist_roll" class="forearm" axis="0 0 1"
                         limited="true" range="-1.9 1.9" actuatorfrcrange="-25 25"/>
                  <geom name="right_hand" type="box" pos="0 0 -0.045" size="0.04 0.015 0.045" material="dark"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Self-collision is off by default (see the geom default); these are the pairs
       that can actually meet in normal use: the two legs against each other. -->
  <contact>
    <pair geom1="left_foot" geom2="right_foot"/>
    <pair geom1="left_foot" geom2="right_shank"/>
    <pair geom1="right_foot" geom2="left_shank"/>
    <pair geom1="left_shank" geom2="right_shank"/>
    <pair geom1="left_thigh" geom2="right_thigh"/>
  </contact>

  <!-- One torque motor per joint, same name and order as the joints; ctrlrange = effort
       limit (the same value also caps the joint force via actuatorfrcrange). -->
  <actuator>
    <motor class="bar_lite" name="left_hip_pitch" joint="left_hip_pitch" ctrlrange="-88 88"/>
    <motor class="bar_lite" name="left_hip_roll" joint="left_hip_roll" ctrlrange="-88 88"/>
    <motor class="bar_lite" name="left_hip_yaw" joint="left_hip_yaw" ctrlrange="-88 88"/>
    <motor class="bar_lite" name="left_knee" joint="left_knee" ctrlrange="-139 139"/>
    <motor class="bar_lite" name="left_ankle_pitch" joint="left_ankle_pitch" ctrlrange="-50 50"/>
    <motor class="bar_lite" name="left_ankle_roll" joint="left_ankle_roll" ctrlrange="-50 50"/>

    <motor class="bar_lite" name="right_hip_pitch" joint="right_hip_pitch" ctrlrange="-88 88"/>
    <motor class="bar_lite" name="right_hip_roll" joint="right_hip_roll" ctrlrange="-88 88"/>
    <motor class="bar_lite" name="right_hip_yaw" joint="right_hip_yaw" ctrlrange="-88 88"/>
    <motor class="bar_lite" name="right_knee" joint="right_knee" ctrlrange="-139 139"/>
    <motor class="bar_lite" name="right_ankle_pitch" joint="right_ankle_pitch" ctrlrange="-50 50"/>
    <motor class="bar_lite" name="right_ankle_roll" joint="right_ankle_roll" ctrlrange="-50 50"/>

    <motor class="bar_lite" name="waist_yaw" joint="waist_yaw" ctrlrange="-88 88"/>

    <motor class="bar_lite" name="left_shoulder_pitch" joint="left_shoulder_pitch" ctrlrange="-25 25"/>
    <motor class="bar_lite" name="left_shoulder_roll" joint="left_shoulder_roll" ctrlrange="-25 25"/>
    <motor class="bar_lite" name="left_shoulder_yaw" joint="left_shoulder_yaw" ctrlrange="-25 25"/>
    <motor class="bar_lite" name="left_elbow" joint="left_elbow" ctrlrange="-25 25"/>
    <motor class="bar_lite" name="left_wrist_roll" joint="left_wrist_roll" ctrlrange="-25 25"/>

    <motor class="bar_lite" name="right_shoulder_pitch" joint="right_shoulder_pitch" ctrlrange="-25 25"/>
    <motor class="bar_lite" name="right_shoulder_roll" joint="right_shoulder_roll" ctrlrange="-25 25"/>
    <motor class="bar_lite" name="right_shoulder_yaw" joint="right_shoulder_yaw" ctrlrange="-25 25"/>
    <motor class="bar_lite" name="right_elbow" joint="right_elbow" ctrlrange="-25 25"/>
    <motor class="bar_lite" name="right_wrist_roll" joint="right_wrist_roll" ctrlrange="-25 25"/>
  </actuator>

  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>

  <!-- "home" = zero pose. qpos is deliberately omitted so the key defaults to qpos0:
       that keeps it valid both here (nq = 23) and after a freejoint is added to the
       pelvis in code (nq = 30), where an explicit 23-long qpos would fail to compile. -->
  <keyframe>
    <key name="home"/>
  </keyframe>
</mujoco>
