<?xml version="1.0"?>
<!-- The Franka Research 3 arm, written from its public description (Franka's
     franka_description robots/fr3/*.yaml, Apache-2.0): joint origins (xyz, rpy) relative
     to the parent link, rotation about the local z axis, limits, damping and friction of
     Franka's simulation description, link inertials (about the centre of mass, in the
     link frame). fr3_link8 is the flange (fixed, 0.107 m along joint 7's axis). No hand
     and no meshes: primitive collision shapes around each link (the forearm tube is
     link 5's, between joints 5 and 6), written for this scene. -->
<robot name="fr3">
  <link name="fr3_link0">
    <inertial>
      <origin xyz="-0.01720 0.00040 0.07450" rpy="0 0 0"/>
      <mass value="2.3966"/>
      <inertia ixx="0.009" ixy="0" ixz="0.002" iyy="0.0115" iyz="0" izz="0.0085"/>
    </inertial>
    <visual name="fr3_base">
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.16"/></geometry>
      <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
    </visual>
  </link>
  <link name="fr3_link1">
    <inertial>
      <origin xyz="0.00000 -0.01813 -0.03860" rpy="0 0 0"/>
      <mass value="2.9275"/>
      <inertia ixx="0.0239273" ixy="1.33179e-05" ixz="-0.000114048" iyy="0.0224822" iyz="-0.00199503" izz="0.0063501"/>
    </inertial>
    <collision name="fr3_shoulder">
      <origin xyz="0 0 -0.11" rpy="0 0 0"/>
      <geometry><capsule radius="0.065" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="fr3_link2">
    <inertial>
      <origin xyz="0.00318 -0.07432 0.00881" rpy="0 0 0"/>
      <mass value="2.9355"/>
      <inertia ixx="0.0419389" ixy="0.000202573" ixz="0.00407778" iyy="0.0251451" iyz="-0.00422522" izz="0.0617021"/>
    </inertial>
    <collision name="fr3_upper_arm">
      <origin xyz="0 -0.12 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.065" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="fr3_link3">
    <inertial>
      <origin xyz="0.04070 -0.00482 -0.02897" rpy="0 0 0"/>
      <mass value="2.2449"/>
      <inertia ixx="0.0241014" ixy="0.00240469" ixz="-0.00285627" iyy="0.0197405" iyz="-0.00210421" izz="0.0190445"/>
    </inertial>
    <collision name="fr3_elbow_lower">
      <origin xyz="0.04 0 -0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
    </collision>
  </link>
  <link name="fr3_link4">
    <inertial>
      <origin xyz="-0.04591 0.06305 -0.00852" rpy="0 0 0"/>
      <mass value="2.6156"/>
      <inertia ixx="0.03453" ixy="0.0132255" ixz="0.0101514" iyy="0.0288816" iyz="-0.000976283" izz="0.0412547"/>
    </inertial>
    <collision name="fr3_elbow">
      <origin xyz="-0.04 0.05 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
    </collision>
  </link>
  <link name="fr3_link5">
    <inertial>
      <origin xyz="-0.00160 0.02925 -0.09730" rpy="0 0 0"/>
      <mass value="2.3271"/>
      <inertia ixx="0.0516103" ixy="-0.00571517" ixz="-0.00356732" iyy="0.0478773" iyz="0.010674" izz="0.0164236"/>
    </inertial>
    <collision name="forearm">
      <origin xyz="0 0.03 -0.16" rpy="0 0 0"/>
      <geometry><capsule radius="0.055" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="fr3_link6">
    <inertial>
      <origin xyz="0.05971 -0.04103 -0.01017" rpy="0 0 0"/>
      <mass value="1.817"/>
      <inertia ixx="0.00541233" ixy="0.00619346" ixz="0.00142193" iyy="0.0140583" iyz="-0.00131408" izz="0.0160808"/>
    </inertial>
    <collision name="fr3_wrist">
      <origin xyz="0.06 -0.02 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.055"/></geometry>
    </collision>
  </link>
  <link name="fr3_link7">
    <inertial>
      <origin xyz="0.00452 0.00863 -0.01616" rpy="0 0 0"/>
      <mass value="0.6271"/>
      <inertia ixx="0.000210924" ixy="-2.4333e-05" ixz="4.56448e-05" iyy="0.000177186" iyz="8.74407e-05" izz="5.99319e-05"/>
    </inertial>
    <collision name="fr3_flange">
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="fr3_link8"/>
  <joint name="fr3_joint1" type="revolute">
    <parent link="fr3_link0"/>
    <child link="fr3_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.7437" upper="2.7437" effort="87.0" velocity="2.62"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="fr3_joint2" type="revolute">
    <parent link="fr3_link1"/>
    <child link="fr3_link2"/>
    <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7837" upper="1.7837" effort="87.0" velocity="2.62"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="fr3_joint3" type="revolute">
    <parent link="fr3_link2"/>
    <child link="fr3_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.570796 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9007" upper="2.9007" effort="87.0" velocity="2.62"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="fr3_joint4" type="revolute">
    <parent link="fr3_link3"/>
    <child link="fr3_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.570796 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0421" upper="-0.1518" effort="87.0" velocity="2.62"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="fr3_joint5" type="revolute">
    <parent link="fr3_link4"/>
    <child link="fr3_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.570796 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8065" upper="2.8065" effort="12.0" velocity="5.26"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="fr3_joint6" type="revolute">
    <parent link="fr3_link5"/>
    <child link="fr3_link6"/>
    <origin xyz="0 0 0" rpy="1.570796 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.5445" upper="4.5169" effort="12.0" velocity="4.18"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="fr3_joint7" type="revolute">
    <parent link="fr3_link6"/>
    <child link="fr3_link7"/>
    <origin xyz="0.088 0 0" rpy="1.570796 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0159" upper="3.0159" effort="12.0" velocity="5.26"/>
    <dynamics damping="0.003" friction="0.2"/>
  </joint>
  <joint name="fr3_joint8" type="fixed">
    <parent link="fr3_link7"/>
    <child link="fr3_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
</robot>
