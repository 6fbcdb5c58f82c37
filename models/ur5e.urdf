<?xml version="1.0"?>
<!--
  Universal Robots UR5e with a suction-cup end effector, hand-written for drake_duallqr.

  Kinematics: UR's published standard DH parameters
      a     = [0, -0.425, -0.3922, 0, 0, 0]            (m)
      d     = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996]   (m)
      alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]             (rad)
  with T_base_tool0 = prod_i Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
  URDF chain: every joint i rotates about its own z axis; the origin of joint i is the
  fixed DH offset Tz(d_{i-1}) Tx(a_{i-1}) Rx(alpha_{i-1}) of link i-1 (identity for joint
  1), so URDF link i's frame is DH frame i-1 turned by q_i about z. The fixed joint
  `flange` (Tz(d_6)) puts `tool0` at DH frame 6. The root link `base` is the DH base frame
  (ROS's base_link is `base` turned by pi about z; the loader welds `base` to the world
  at Rz(pi), so that world = base_link).

  Dynamics: UR's published link masses; centres of mass are UR's published values
  (given in DH frame i) mapped into URDF link frame i by the fixed DH offset
  (p_Li_com = Tz(d_i) Tx(a_i) Rx(alpha_i) p_DHi_com). Inertias about the com are those of
  solid cylinders (mass m, radius r, length l, along the link's main geometry):
  I_axis = m r^2 / 2, I_transverse = m (3 r^2 + l^2) / 12 (always physically valid).
  Geometry: primitive cylinders only (visual == collision). The arm's self-collisions are
  filtered out (collision filter group at the end): the experiments are collision-free by
  design and only arm/cup vs. apple contact matters.

  End effector (same file, after tool0): `suction_cup` (welded to tool0, 0.1 kg bellows
  0.11 m long along +z_tool0, mouth radius 0.0175 m) and the massless frame link `tool` at
  the cup mouth: p_tool0_tool = (0, 0, 0.11), R_tool0_tool columns x = -x_tool0,
  y = -z_tool0, z = -y_tool0 (rpy = (-pi/2, 0, pi)): the cup points along -Y_tool.
-->
<robot name="ur5e" xmlns:drake="http://drake.mit.edu">
  <material name="ur_blue"><color rgba="0.55 0.70 0.85 1"/></material>
  <material name="ur_silver"><color rgba="0.80 0.80 0.82 1"/></material>
  <material name="ur_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="cup_black"><color rgba="0.10 0.10 0.10 1"/></material>
  <material name="cup_blue"><color rgba="0.20 0.35 0.75 1"/></material>

  <!-- DH base frame. Mass of the fixed base: irrelevant once welded. -->
  <link name="base">
    <inertial><origin xyz="0 0 0.045"/><mass value="4.0"/>
      <inertia ixx="0.008325" ixy="0" ixz="0" iyy="0.008325" iyz="0" izz="0.01125"/></inertial>
    <visual name="base_visual_0">
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.09"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="base_collision_0">
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.09"/></geometry>
    </collision>
  </link>

  <!-- joint 1: origin = DH offset of link 0 (Tz(0) Tx(0) Rx(0)) -->
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base"/><child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
  </joint>
  <!-- com: UR DH-frame com 0 -0.02561 0.00193 -> link frame; inertia: solid cylinder along z, r = 0.06, l = 0.15 -->
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 -0.00193 0.13689" rpy="0 0 0"/>
      <mass value="3.761"/>
      <inertia ixx="0.0104368" ixy="0" ixz="0" iyy="0.0104368" iyz="0" izz="0.0067698"/>
    </inertial>
    <visual name="shoulder_link_visual_0">
      <origin xyz="0 0 0.1225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.065"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual name="shoulder_link_visual_1">
      <origin xyz="0 -0.005 0.1625" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.13"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_collision_0">
      <origin xyz="0 0 0.1225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.065"/></geometry>
    </collision>
    <collision name="shoulder_link_collision_1">
      <origin xyz="0 -0.005 0.1625" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.13"/></geometry>
    </collision>
  </link>

  <!-- joint 2: origin = DH offset of link 1 (Tz(0.1625) Tx(0) Rx(pi/2)) -->
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0 0.1625" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
  </joint>
  <!-- com: UR DH-frame com 0.2125 0 0.11336 -> link frame; inertia: solid cylinder along x, r = 0.054, l = 0.425 -->
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.2125 0 0.11336" rpy="0 0 0"/>
      <mass value="8.058"/>
      <inertia ixx="0.0117486" ixy="0" ixz="0" iyy="0.127164" iyz="0" izz="0.127164"/>
    </inertial>
    <visual name="upper_arm_link_visual_0">
      <origin xyz="0 0 0.1275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.115"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual name="upper_arm_link_visual_1">
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.305"/></geometry>
      <material name="ur_silver"/>
    </visual>
    <visual name="upper_arm_link_visual_2">
      <origin xyz="-0.425 0 0.1275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.115"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_collision_0">
      <origin xyz="0 0 0.1275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.115"/></geometry>
    </collision>
    <collision name="upper_arm_link_collision_1">
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.305"/></geometry>
    </collision>
    <collision name="upper_arm_link_collision_2">
      <origin xyz="-0.425 0 0.1275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.115"/></geometry>
    </collision>
  </link>

  <!-- joint 3: origin = DH offset of link 2 (Tz(0) Tx(-0.425) Rx(0)) -->
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
  </joint>
  <!-- com: UR DH-frame com 0.15 0 0.0265 -> link frame; inertia: solid cylinder along x, r = 0.05, l = 0.3922 -->
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.2422 0 0.0265" rpy="0 0 0"/>
      <mass value="2.846"/>
      <inertia ixx="0.0035575" ixy="0" ixz="0" iyy="0.0382599" iyz="0" izz="0.0382599"/>
    </inertial>
    <visual name="forearm_link_visual_0">
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.115"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual name="forearm_link_visual_1">
      <origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.038" length="0.2922"/></geometry>
      <material name="ur_silver"/>
    </visual>
    <visual name="forearm_link_visual_2">
      <origin xyz="-0.3922 0 0.024" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.128"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_collision_0">
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.115"/></geometry>
    </collision>
    <collision name="forearm_link_collision_1">
      <origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.038" length="0.2922"/></geometry>
    </collision>
    <collision name="forearm_link_collision_2">
      <origin xyz="-0.3922 0 0.024" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.128"/></geometry>
    </collision>
  </link>

  <!-- joint 4: origin = DH offset of link 3 (Tz(0) Tx(-0.3922) Rx(0)) -->
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
  </joint>
  <!-- com: UR DH-frame com 0 -0.0018 0.01634 -> link frame; inertia: solid cylinder along y, r = 0.045, l = 0.12 -->
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 -0.01634 0.1315" rpy="0 0 0"/>
      <mass value="1.37"/>
      <inertia ixx="0.00233756" ixy="0" ixz="0" iyy="0.00138713" iyz="0" izz="0.00233756"/>
    </inertial>
    <visual name="wrist_1_link_visual_0">
      <origin xyz="0 -0.005 0.1333" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_1_link_collision_0">
      <origin xyz="0 -0.005 0.1333" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
  </link>

  <!-- joint 5: origin = DH offset of link 4 (Tz(0.1333) Tx(0) Rx(pi/2)) -->
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0 0.1333" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
  </joint>
  <!-- com: UR DH-frame com 0 0.0018 0.01634 -> link frame; inertia: solid cylinder along y, r = 0.045, l = 0.12 -->
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0.01634 0.0979" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00221813" ixy="0" ixz="0" iyy="0.00131625" iyz="0" izz="0.00221813"/>
    </inertial>
    <visual name="wrist_2_link_visual_0">
      <origin xyz="0 0.0075 0.0997" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.105"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_2_link_collision_0">
      <origin xyz="0 0.0075 0.0997" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.105"/></geometry>
    </collision>
  </link>

  <!-- joint 6: origin = DH offset of link 5 (Tz(0.0997) Tx(0) Rx(-pi/2)) -->
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.0997" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
  </joint>
  <!-- com: UR DH-frame com 0 0 -0.001159 -> link frame; inertia: solid cylinder along z, r = 0.032, l = 0.04 -->
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0.098441" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="0.000142107" ixy="0" ixz="0" iyy="0.000142107" iyz="0" izz="0.00018688"/>
    </inertial>
    <visual name="wrist_3_link_visual_0">
      <origin xyz="0 0 0.0798" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.0396"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="wrist_3_link_collision_0">
      <origin xyz="0 0 0.0798" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.0396"/></geometry>
    </collision>
  </link>

  <!-- flange: DH offset of link 6, Tz(0.0996); tool0 = DH frame 6 (massless frame). -->
  <joint name="flange" type="fixed">
    <parent link="wrist_3_link"/><child link="tool0"/>
    <origin xyz="0 0 0.0996" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>

  <!-- Suction cup: 0.11 m bellows along +z_tool0, mouth radius 0.0175 m, 0.1 kg. -->
  <joint name="tool0_suction_cup" type="fixed">
    <parent link="tool0"/><child link="suction_cup"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="suction_cup">
    <!-- solid cylinder r = 0.0175, l = 0.11, com at mid-length -->
    <inertial><origin xyz="0 0 0.055"/><mass value="0.1"/>
      <inertia ixx="0.00010849" ixy="0" ixz="0" iyy="0.00010849" iyz="0" izz="1.53125e-05"/></inertial>
    <visual name="suction_cup_visual_0">
      <origin xyz="0 0 0.0075"/>
      <geometry><cylinder radius="0.02" length="0.015"/></geometry>
      <material name="cup_black"/>
    </visual>
    <visual name="suction_cup_visual_1">
      <origin xyz="0 0 0.0225"/>
      <geometry><cylinder radius="0.012" length="0.015"/></geometry>
      <material name="cup_blue"/>
    </visual>
    <visual name="suction_cup_visual_2">
      <origin xyz="0 0 0.0375"/>
      <geometry><cylinder radius="0.0155" length="0.015"/></geometry>
      <material name="cup_blue"/>
    </visual>
    <visual name="suction_cup_visual_3">
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.0125" length="0.01"/></geometry>
      <material name="cup_blue"/>
    </visual>
    <visual name="suction_cup_visual_4">
      <origin xyz="0 0 0.0625"/>
      <geometry><cylinder radius="0.0165" length="0.015"/></geometry>
      <material name="cup_blue"/>
    </visual>
    <visual name="suction_cup_visual_5">
      <origin xyz="0 0 0.075"/>
      <geometry><cylinder radius="0.0135" length="0.01"/></geometry>
      <material name="cup_blue"/>
    </visual>
    <visual name="suction_cup_visual_6">
      <origin xyz="0 0 0.0875"/>
      <geometry><cylinder radius="0.017" length="0.015"/></geometry>
      <material name="cup_blue"/>
    </visual>
    <visual name="suction_cup_visual_7">
      <origin xyz="0 0 0.0995"/>
      <geometry><cylinder radius="0.0145" length="0.009"/></geometry>
      <material name="cup_blue"/>
    </visual>
    <visual name="suction_cup_visual_8">
      <origin xyz="0 0 0.107"/>
      <geometry><cylinder radius="0.0175" length="0.006"/></geometry>
      <material name="cup_black"/>
    </visual>
    <!-- collision: bellows body and a thin cylinder at the mouth -->
    <collision name="suction_cup_bellows">
      <origin xyz="0 0 0.0525"/>
      <geometry><cylinder radius="0.015" length="0.105"/></geometry>
    </collision>
    <collision name="suction_cup_mouth">
      <origin xyz="0 0 0.1075"/>
      <geometry><cylinder radius="0.0175" length="0.005"/></geometry>
    </collision>
  </link>

  <!-- tool frame at the cup mouth; R_tool0_tool = [[-1,0,0],[0,0,-1],[0,-1,0]] = Rz(pi) Rx(-pi/2) -->
  <joint name="suction_cup_tool" type="fixed">
    <parent link="suction_cup"/><child link="tool"/>
    <origin xyz="0 0 0.11" rpy="-1.5707963267948966 0 3.141592653589793"/>
  </joint>
  <link name="tool"/>

  <!-- One actuator per joint (effort limits from the joints' <limit effort>). -->
  <transmission name="shoulder_pan_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_pan_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="shoulder_lift_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_lift_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_lift_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="elbow_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="elbow_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_1_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_2_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_3_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_3_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>

  <!-- No self-collision within the arm + cup. -->
  <drake:collision_filter_group name="ur5e_self">
    <drake:member link="base"/>
    <drake:member link="shoulder_link"/>
    <drake:member link="upper_arm_link"/>
    <drake:member link="forearm_link"/>
    <drake:member link="wrist_1_link"/>
    <drake:member link="wrist_2_link"/>
    <drake:member link="wrist_3_link"/>
    <drake:member link="suction_cup"/>
    <drake:ignored_collision_filter_group name="ur5e_self"/>
  </drake:collision_filter_group>
</robot>
