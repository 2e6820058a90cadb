<?xml version="1.0"?>
<!-- The PR2's torso and right arm, written from Willow Garage's description
     (pr2_description 1.13.1, BSD): joint origins (rpy 0), axes, limits (velocity already
     scaled by 0.6), damping and link inertials. The torso lift is fixed at 0.2 m (the
     torso frame 0.739675 + 0.2 m above base_link, which stands 0.051 m above the floor).
     The three roll links are the description's 0.1 kg dummies left massless: their
     rotor inertia is the robot TOML's armature instead. No meshes (.dae does not
     load): primitive collision and visual shapes (capsules as urdf-rs and MuJoCo read
     them), those of the scene's former hand-written arm. -->
<robot name="pr2_right_arm">
  <link name="base_link">
    <visual name="base">
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><box size="0.66 0.66 0.24"/></geometry>
      <material name="dark"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="torso_lift_link">
    <inertial>
      <origin xyz="-0.1 0 -0.0885" rpy="0 0 0"/>
      <mass value="36.248046"/>
      <inertia ixx="2.771653750257" ixy="0.004284522609" ixz="-0.160418504506" iyy="2.510019507959" iyz="0.029664468704" izz="0.526432355569"/>
    </inertial>
    <visual name="torso">
      <origin xyz="-0.1 0 -0.3" rpy="0 0 0"/>
      <geometry><box size="0.2 0.32 0.7"/></geometry>
      <material name="dark"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="r_shoulder_pan_link">
    <inertial>
      <origin xyz="-0.001201 0.024513 -0.098231" rpy="0 0 0"/>
      <mass value="25.799322"/>
      <inertia ixx="0.86617914248" ixy="-0.06086507933" ixz="-0.12118061183" iyy="0.87421714893" iyz="-0.05886609911" izz="0.27353821674"/>
    </inertial>
    <visual name="shoulder_pan">
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><capsule radius="0.09" length="0.3"/></geometry>
    </visual>
  </link>
  <link name="r_shoulder_lift_link">
    <inertial>
      <origin xyz="0.02195 -0.02664 -0.03127" rpy="0 0 0"/>
      <mass value="2.74988"/>
      <inertia ixx="0.02105584615" ixy="0.00496704022" ixz="-0.00194808955" iyy="0.02127223737" iyz="0.0011042549" izz="0.01975753814"/>
    </inertial>
    <visual name="shoulder_lift">
      <geometry><sphere radius="0.08"/></geometry>
    </visual>
  </link>
  <link name="r_upper_arm_roll_link"/>
  <link name="r_upper_arm_link">
    <inertial>
      <origin xyz="0.21398 -0.01621 -0.00020" rpy="0 0 0"/>
      <mass value="6.01769"/>
      <inertia ixx="0.01537748957" ixy="0.00375711247" ixz="-0.00070852914" iyy="0.0747367044" iyz="-0.0001793645" izz="0.07608763307"/>
    </inertial>
    <collision name="upper_arm">
      <origin xyz="0.23 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.06" length="0.22"/></geometry>
    </collision>
  </link>
  <link name="r_elbow_flex_link">
    <inertial>
      <origin xyz="0.01014 0.00032 -0.01211" rpy="0 0 0"/>
      <mass value="1.90327"/>
      <inertia ixx="0.00346541989" ixy="4.066825e-05" ixz="0.00043171614" iyy="0.00441606455" iyz="-3.968914e-05" izz="0.00359156824"/>
    </inertial>
    <collision name="elbow">
      <geometry><sphere radius="0.055"/></geometry>
    </collision>
  </link>
  <link name="r_forearm_roll_link"/>
  <link name="r_forearm_link">
    <inertial>
      <origin xyz="0.18791 -0.00017 -0.00912" rpy="0 0 0"/>
      <mass value="2.57968"/>
      <inertia ixx="0.00364857222" ixy="5.215877e-05" ixz="0.00071534842" iyy="0.01507736897" iyz="-1.31077e-05" izz="0.01659310749"/>
    </inertial>
    <collision name="forearm">
      <origin xyz="0.175 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.045" length="0.19"/></geometry>
    </collision>
  </link>
  <link name="r_wrist_flex_link">
    <inertial>
      <origin xyz="-0.00157 0.0 -0.00075" rpy="0 0 0"/>
      <mass value="0.61402"/>
      <inertia ixx="0.00065165722" ixy="2.8864e-07" ixz="3.03477e-06" iyy="0.00019824443" iyz="-2.2645e-07" izz="0.00064450498"/>
    </inertial>
    <collision name="wrist_flex">
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <link name="r_wrist_roll_link"/>
  <link name="r_gripper_palm_link">
    <inertial>
      <origin xyz="0.06623 0.00053 -0.00119" rpy="0 0 0"/>
      <mass value="0.58007"/>
      <inertia ixx="0.00035223921" ixy="-1.580476e-05" ixz="-9.175e-07" iyy="0.00067741312" iyz="-5.9554e-07" izz="0.00086563316"/>
    </inertial>
    <collision name="palm">
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.08 0.05"/></geometry>
    </collision>
    <collision name="finger_l">
      <origin xyz="0.15 0.018 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.016 0.024"/></geometry>
    </collision>
    <collision name="finger_r">
      <origin xyz="0.15 -0.018 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.016 0.024"/></geometry>
    </collision>
  </link>
  <link name="r_gripper_tool_frame"/>
  <joint name="torso_lift_fixed" type="fixed">
    <parent link="base_link"/>
    <child link="torso_lift_link"/>
    <origin xyz="-0.05 0 0.939675" rpy="0 0 0"/>
  </joint>
  <joint name="r_shoulder_pan_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="r_shoulder_pan_link"/>
    <origin xyz="0 -0.188 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.2854" upper="0.7146" effort="30" velocity="2.088"/>
    <dynamics damping="10.0"/>
  </joint>
  <joint name="r_shoulder_lift_joint" type="revolute">
    <parent link="r_shoulder_pan_link"/>
    <child link="r_shoulder_lift_link"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5236" upper="1.3963" effort="30" velocity="2.082"/>
    <dynamics damping="10.0"/>
  </joint>
  <joint name="r_upper_arm_roll_joint" type="revolute">
    <parent link="r_shoulder_lift_link"/>
    <child link="r_upper_arm_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.9" upper="0.8" effort="30" velocity="3.27"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="r_upper_arm_joint" type="fixed">
    <parent link="r_upper_arm_roll_link"/>
    <child link="r_upper_arm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="r_elbow_flex_joint" type="revolute">
    <parent link="r_upper_arm_link"/>
    <child link="r_elbow_flex_link"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.3213" upper="0.0" effort="30" velocity="3.3"/>
    <dynamics damping="1.0"/>
  </joint>
  <joint name="r_forearm_roll_joint" type="continuous">
    <parent link="r_elbow_flex_link"/>
    <child link="r_forearm_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="30" velocity="3.6"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="r_forearm_joint" type="fixed">
    <parent link="r_forearm_roll_link"/>
    <child link="r_forearm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="r_wrist_flex_joint" type="revolute">
    <parent link="r_forearm_link"/>
    <child link="r_wrist_flex_link"/>
    <origin xyz="0.321 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.18" upper="0.0" effort="10" velocity="3.078"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="r_wrist_roll_joint" type="continuous">
    <parent link="r_wrist_flex_link"/>
    <child link="r_wrist_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="10" velocity="3.6"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="r_gripper_palm_joint" type="fixed">
    <parent link="r_wrist_roll_link"/>
    <child link="r_gripper_palm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="r_gripper_tool_joint" type="fixed">
    <parent link="r_gripper_palm_link"/>
    <child link="r_gripper_tool_frame"/>
    <origin xyz="0.18 0 0" rpy="0 0 0"/>
  </joint>
</robot>
