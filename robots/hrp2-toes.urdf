<?xml version="1.0"?>
<!--
  hrp2-toes.urdf: OUR HRP-2 variant with a toe joint in each foot (thesis 3.3), made for this
  project from hrp2.urdf; HRP-2 has no toe joint. Each foot is split into a heel link (the
  ankle-roll link, with the sole frame under the ankle) and a toe link carried by a pitch joint
  on the sole plane 0.06 m ahead of the ankle (p_T^x, [CHO]); the toe plate reaches 0.135 m
  ahead of the ankle, the frontal border the thesis' stiffness K implies (45 deg at 0.135 m,
  3.3.1), so the flat foot is 0.2436 m long (HRP-2's heel, 0.1086 m behind the ankle, kept).
  The foot's 1.0 kg is split 0.9 kg heel, 0.1 kg toe; everything else is hrp2.urdf's.

  hrp2.urdf's header follows.
  hrp2.urdf: a simplified HRP-2 for the walkgen LMPC, written for this project from published
  figures (no file of any other project was copied; the HRP-2 model files are not public).
  Primitive shapes only (boxes and cylinders), no meshes.

  Sources (see /work/shared/notes/robot-parameters.md):
  [SOT]  stack-of-tasks/sot-hrp2: half-sitting waist height 0.648702 m and leg angles;
         the foot force-sensor frame 0.105 m below the ankle.
  [MWG]  aldebaran/mpc-walkgen bench-solvers-humanoid.cpp ("Robot parameters (HRP-2)"):
         ankle 0.105 m above the sole, sole 0.2172 m (x) x 0.138 m (y) centred on the ankle,
         feet at y = +-0.095 in half-sitting; HipYawData limits.
  [JWG]  jrl-umi3218/jrl-walkgen: CoM height 0.814 m (0.8078 m in the half-sitting tests).
  [KAN]  Kaneko et al., "Humanoid robot HRP-2", ICRA 2004: 1539 mm, 58 kg.
  [DER]  derived: thigh = shank = 0.30 m reproduce the waist height,
         0.105 + 0.3 cos(26 deg) + 0.3 cos(24 deg) = 0.648702 m in half-sitting.
  [CHO]  chosen for this model, not an HRP-2 figure: the mass split between links, the link
         shapes, the upper-body dimensions and every joint limit except hip yaw. The masses
         are set so that the total is 58 kg [KAN] and the CoM in half-sitting is 0.81 m above
         the soles (between the 0.8078 and 0.814 m of [JWG]) and above the ankles in x.

  Frames: x forward, y left, z up. The root link is the waist; the hip joints lie in the waist
  frame at y = +-0.095 [MWG], so the waist ends 0.6487 m above the soles in half-sitting.
  Joint axes follow the HRP-2 order per leg: hip yaw (z), hip roll (x), hip pitch (y),
  knee (y), ankle pitch (y), ankle roll (x). l_sole / r_sole lie on the ground under the
  ankle; their collision box is the sole rectangle.
-->
<robot name="hrp2-toes">
  <material name="grey"><color rgba="0.7 0.7 0.72 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.3 1"/></material>
  <material name="blue"><color rgba="0.2 0.35 0.75 1"/></material>

  <!-- Root. Pelvis housing the hip-yaw motors [CHO]: 0.20 x 0.30 x 0.16 m box, 8 kg. -->
  <link name="waist">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.0770667" ixy="0" ixz="0" iyy="0.0437333" iyz="0" izz="0.0866667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.2 0.3 0.16"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <!-- Chest yaw 0.10 m above the waist; limits [CHO]. -->
  <joint name="chest_y" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="waist"/>
    <child link="chest_yaw_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="0.785398" effort="150" velocity="3"/>
  </joint>
  <!-- Chest yaw/pitch housing [CHO]. -->
  <link name="chest_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000554167" ixy="0" ixz="0" iyy="0.000554167" iyz="0" izz="0.0009"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.05"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- Chest pitch; limits [CHO]. -->
  <joint name="chest_p" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="chest_yaw_link"/>
    <child link="chest"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.087266" upper="1.0472" effort="150" velocity="3"/>
  </joint>
  <!-- Torso [CHO]: 0.28 x 0.36 x 0.55 m box, 23.7 kg, the heaviest link; its CoM (tuned) sets the robot CoM (0.81 m above the soles, x over the ankles, in half-sitting). -->
  <link name="chest">
    <inertial>
      <origin xyz="0.002 0 0.226" rpy="0 0 0"/>
      <mass value="23.7"/>
      <inertia ixx="0.853398" ixy="0" ixz="0" iyy="0.752278" iyz="0" izz="0.4108"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><box size="0.28 0.36 0.55"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <!-- Neck on top of the torso, 0.65 m above the waist [CHO]. -->
  <joint name="neck" type="fixed">
    <origin xyz="0 0 0.55" rpy="0 0 0"/>
    <parent link="chest"/>
    <child link="head"/>
  </joint>
  <!-- Head [CHO]: 0.20 x 0.20 x 0.24 m box, 3 kg; its top is 1.539 m above the soles in half-sitting, the HRP-2 height [KAN]. -->
  <link name="head">
    <inertial>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.0244" ixy="0" ixz="0" iyy="0.0244" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><box size="0.2 0.2 0.24"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- ============ left arm: shoulder pitch (y), shoulder roll (x), elbow (y) [CHO] ============ -->
  <!-- Shoulder 0.58 m above the waist, 0.25 m off the midline [CHO]. -->
  <joint name="l_shoulder_p" type="revolute">
    <origin xyz="0 0.25 0.48" rpy="0 0 0"/>
    <parent link="chest"/>
    <child link="l_shoulder_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="1.0472" effort="80" velocity="3"/>
  </joint>
  <link name="l_shoulder_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000579167" ixy="0" ixz="0" iyy="0.000579167" iyz="0" izz="0.000625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="l_shoulder_r" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="l_shoulder_link"/>
    <child link="l_upper_arm"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.174533" upper="1.65806" effort="80" velocity="3"/>
  </joint>
  <!-- Upper arm: 0.25 m cylinder, 1.6 kg [CHO]. -->
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.00914333" ixy="0" ixz="0" iyy="0.00914333" iyz="0" izz="0.00162"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.25"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="l_elbow" type="revolute">
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.44346" upper="0" effort="60" velocity="3"/>
  </joint>
  <!-- Forearm and hand: 0.30 m cylinder, 1.5 kg [CHO]. -->
  <link name="l_forearm">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.01185" ixy="0" ixz="0" iyy="0.01185" iyz="0" izz="0.0012"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- ============ right arm: shoulder pitch (y), shoulder roll (x), elbow (y) [CHO] ============ -->
  <!-- Shoulder 0.58 m above the waist, 0.25 m off the midline [CHO]. -->
  <joint name="r_shoulder_p" type="revolute">
    <origin xyz="0 -0.25 0.48" rpy="0 0 0"/>
    <parent link="chest"/>
    <child link="r_shoulder_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="1.0472" effort="80" velocity="3"/>
  </joint>
  <link name="r_shoulder_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000579167" ixy="0" ixz="0" iyy="0.000579167" iyz="0" izz="0.000625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="r_shoulder_r" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="r_shoulder_link"/>
    <child link="r_upper_arm"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.65806" upper="0.174533" effort="80" velocity="3"/>
  </joint>
  <!-- Upper arm: 0.25 m cylinder, 1.6 kg [CHO]. -->
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.00914333" ixy="0" ixz="0" iyy="0.00914333" iyz="0" izz="0.00162"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.25"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="r_elbow" type="revolute">
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.44346" upper="0" effort="60" velocity="3"/>
  </joint>
  <!-- Forearm and hand: 0.30 m cylinder, 1.5 kg [CHO]. -->
  <link name="r_forearm">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.01185" ixy="0" ixz="0" iyy="0.01185" iyz="0" izz="0.0012"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- ============ left leg ============ -->
  <!-- Hip yaw at y = +0.095 (hips 0.19 m apart) [MWG]. Limits [-30, +45] deg and 3.54108 rad/s [MWG HipYawData] (the right leg mirrors the left). -->
  <joint name="l_hip_y" type="revolute">
    <origin xyz="0 0.095 0" rpy="0 0 0"/>
    <parent link="waist"/>
    <child link="l_hip_y_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.523599" upper="0.785398" effort="200" velocity="3.54108"/>
  </joint>
  <link name="l_hip_y_link">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000695" ixy="0" ixz="0" iyy="0.000695" iyz="0" izz="0.00075"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- Hip roll; limits [CHO]. -->
  <joint name="l_hip_r" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="l_hip_y_link"/>
    <child link="l_hip_r_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.349066" upper="0.785398" effort="200" velocity="4"/>
  </joint>
  <link name="l_hip_r_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.000853333" ixy="0" ixz="0" iyy="0.000853333" iyz="0" izz="0.000853333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.08"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- Hip pitch; limits [CHO]. -->
  <joint name="l_hip_p" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="l_hip_r_link"/>
    <child link="l_thigh"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="0.785398" effort="300" velocity="4"/>
  </joint>
  <!-- Thigh 0.30 m [DER]; 3.2 kg [CHO]. -->
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0.02688" ixy="0" ixz="0" iyy="0.02688" iyz="0" izz="0.00576"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <!-- Knee 0.30 m below the hip [DER]; limits [CHO]. -->
  <joint name="l_knee" type="revolute">
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.61799" effort="300" velocity="4"/>
  </joint>
  <!-- Shank 0.30 m [DER]; 2.0 kg [CHO]. -->
  <link name="l_shank">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.01625" ixy="0" ixz="0" iyy="0.01625" iyz="0" izz="0.0025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <!-- Ankle pitch 0.30 m below the knee [DER]; limits [CHO]. -->
  <joint name="l_ankle_p" type="revolute">
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <parent link="l_shank"/>
    <child link="l_ankle_p_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.309" upper="0.733038" effort="200" velocity="4"/>
  </joint>
  <link name="l_ankle_p_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="8.33333e-05" ixy="0" ixz="0" iyy="8.33333e-05" iyz="0" izz="8.33333e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.05"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- Ankle roll, on the ankle-pitch axis; limits [CHO]. -->
  <joint name="l_ankle_r" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="l_ankle_p_link"/>
    <child link="l_foot"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.610865" upper="0.349066" effort="200" velocity="4"/>
  </joint>
  <!-- Ankle-roll link: foot body between the ankle and the sole, 1.0 kg [CHO]. -->
  <link name="l_foot">
    <inertial>
      <origin xyz="-0.01 0 -0.07" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0021" ixy="0" ixz="0" iyy="0.0038" iyz="0" izz="0.0047"/>
    </inertial>
    <visual>
      <origin xyz="-0.0243 0 -0.0575" rpy="0 0 0"/>
      <geometry><box size="0.1686 0.138 0.095"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <!-- Toe joint (ours, thesis 3.3): pitch on the sole plane, 0.06 m ahead of the ankle (p_T^x).
       Its axis is -y, so a positive angle lifts the heel about the toe: q is the toe angle
       p_T^phi of (3.10), from 0 (flat) to 45 deg (the thesis' largest). -->
  <joint name="l_toe" type="revolute">
    <origin xyz="0.06 0 -0.105" rpy="0 0 0"/>
    <parent link="l_foot"/>
    <child link="l_toe_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.785398" effort="100" velocity="4"/>
  </joint>
  <!-- Toe plate 0.075 (x) x 0.138 (y) x 0.02 m, its front at 0.135 m ahead of the ankle; 0.1 kg [CHO]. -->
  <link name="l_toe_link">
    <inertial>
      <origin xyz="0.0375 0 0.01" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00021"/>
    </inertial>
    <visual>
      <origin xyz="0.0375 0 0.01" rpy="0 0 0"/>
      <geometry><box size="0.075 0.138 0.02"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.0375 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.075 0.138 0.01"/></geometry>
    </collision>
  </link>
  <!-- Sole frame on the ground, 0.105 m under the ankle axis [MWG, SOT]. -->
  <joint name="l_sole_joint" type="fixed">
    <origin xyz="0 0 -0.105" rpy="0 0 0"/>
    <parent link="l_foot"/>
    <child link="l_sole"/>
  </joint>
  <!-- Sole frame under the ankle, on the heel. Its collision box is the whole flat foot, heel
       and toe plates, 0.2436 (x) x 0.138 (y) m from 0.1086 m behind the ankle to 0.135 m ahead
       (the support while the foot is flat); its visual is the heel plate. Massless. -->
  <link name="l_sole">
    <visual>
      <origin xyz="-0.0243 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.1686 0.138 0.01"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.0132 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.2436 0.138 0.01"/></geometry>
    </collision>
  </link>

  <!-- ============ right leg ============ -->
  <!-- Hip yaw at y = -0.095 (hips 0.19 m apart) [MWG]. Limits [-45, +30] deg and 3.54108 rad/s [MWG HipYawData] (the right leg mirrors the left). -->
  <joint name="r_hip_y" type="revolute">
    <origin xyz="0 -0.095 0" rpy="0 0 0"/>
    <parent link="waist"/>
    <child link="r_hip_y_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="0.523599" effort="200" velocity="3.54108"/>
  </joint>
  <link name="r_hip_y_link">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000695" ixy="0" ixz="0" iyy="0.000695" iyz="0" izz="0.00075"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- Hip roll; limits [CHO]. -->
  <joint name="r_hip_r" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="r_hip_y_link"/>
    <child link="r_hip_r_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.785398" upper="0.349066" effort="200" velocity="4"/>
  </joint>
  <link name="r_hip_r_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.000853333" ixy="0" ixz="0" iyy="0.000853333" iyz="0" izz="0.000853333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.08"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- Hip pitch; limits [CHO]. -->
  <joint name="r_hip_p" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="r_hip_r_link"/>
    <child link="r_thigh"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="0.785398" effort="300" velocity="4"/>
  </joint>
  <!-- Thigh 0.30 m [DER]; 3.2 kg [CHO]. -->
  <link name="r_thigh">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0.02688" ixy="0" ixz="0" iyy="0.02688" iyz="0" izz="0.00576"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <!-- Knee 0.30 m below the hip [DER]; limits [CHO]. -->
  <joint name="r_knee" type="revolute">
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.61799" effort="300" velocity="4"/>
  </joint>
  <!-- Shank 0.30 m [DER]; 2.0 kg [CHO]. -->
  <link name="r_shank">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.01625" ixy="0" ixz="0" iyy="0.01625" iyz="0" izz="0.0025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <!-- Ankle pitch 0.30 m below the knee [DER]; limits [CHO]. -->
  <joint name="r_ankle_p" type="revolute">
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <parent link="r_shank"/>
    <child link="r_ankle_p_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.309" upper="0.733038" effort="200" velocity="4"/>
  </joint>
  <link name="r_ankle_p_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="8.33333e-05" ixy="0" ixz="0" iyy="8.33333e-05" iyz="0" izz="8.33333e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.05"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- Ankle roll, on the ankle-pitch axis; limits [CHO]. -->
  <joint name="r_ankle_r" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="r_ankle_p_link"/>
    <child link="r_foot"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.349066" upper="0.610865" effort="200" velocity="4"/>
  </joint>
  <!-- Ankle-roll link: foot body between the ankle and the sole, 1.0 kg [CHO]. -->
  <link name="r_foot">
    <inertial>
      <origin xyz="-0.01 0 -0.07" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0021" ixy="0" ixz="0" iyy="0.0038" iyz="0" izz="0.0047"/>
    </inertial>
    <visual>
      <origin xyz="-0.0243 0 -0.0575" rpy="0 0 0"/>
      <geometry><box size="0.1686 0.138 0.095"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <!-- Toe joint (ours, thesis 3.3): pitch on the sole plane, 0.06 m ahead of the ankle (p_T^x).
       Its axis is -y, so a positive angle lifts the heel about the toe: q is the toe angle
       p_T^phi of (3.10), from 0 (flat) to 45 deg (the thesis' largest). -->
  <joint name="r_toe" type="revolute">
    <origin xyz="0.06 0 -0.105" rpy="0 0 0"/>
    <parent link="r_foot"/>
    <child link="r_toe_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.785398" effort="100" velocity="4"/>
  </joint>
  <!-- Toe plate 0.075 (x) x 0.138 (y) x 0.02 m, its front at 0.135 m ahead of the ankle; 0.1 kg [CHO]. -->
  <link name="r_toe_link">
    <inertial>
      <origin xyz="0.0375 0 0.01" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00021"/>
    </inertial>
    <visual>
      <origin xyz="0.0375 0 0.01" rpy="0 0 0"/>
      <geometry><box size="0.075 0.138 0.02"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.0375 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.075 0.138 0.01"/></geometry>
    </collision>
  </link>
  <!-- Sole frame on the ground, 0.105 m under the ankle axis [MWG, SOT]. -->
  <joint name="r_sole_joint" type="fixed">
    <origin xyz="0 0 -0.105" rpy="0 0 0"/>
    <parent link="r_foot"/>
    <child link="r_sole"/>
  </joint>
  <!-- Sole frame under the ankle, on the heel. Its collision box is the whole flat foot, heel
       and toe plates, 0.2436 (x) x 0.138 (y) m from 0.1086 m behind the ankle to 0.135 m ahead
       (the support while the foot is flat); its visual is the heel plate. Massless. -->
  <link name="r_sole">
    <visual>
      <origin xyz="-0.0243 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.1686 0.138 0.01"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.0132 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.2436 0.138 0.01"/></geometry>
    </collision>
  </link>
</robot>
