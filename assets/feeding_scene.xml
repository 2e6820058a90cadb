<!--
  feedlab feeding scene: a PR2 torso and right arm (7 DOF) holding an instrumented spoon,
  a seated person with a movable head and lips, a table and a bowl of food.

  Kinematics, joint limits, damping and link inertials follow pr2_description 1.13.1
  (see shared/reference/pr2-right-arm.md); the 0.1 kg roll dummies are modelled as joint
  armature. Geometry is primitive. Everything a scenario varies (the person's position,
  the utensil's length and mass, the food) is set by name from the scenario at run time,
  so the values here are nominal defaults.

  Collision bits: 1 static world, 2 arm links, 4 utensil, 8 person. The arm collides with
  the world and the person; the utensil with the world, the bowl and the person; arm links
  never with each other (MuJoCo would otherwise report phantom self-contacts).
-->
<mujoco model="feedlab_feeding">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81" cone="elliptic"/>
  <size memory="2M"/>

  <default>
    <geom contype="1" conaffinity="14" friction="0.8 0.01 0.001" solref="0.01 1" solimp="0.9 0.95 0.001"/>
    <default class="arm">
      <geom contype="2" conaffinity="1" rgba="0.75 0.78 0.82 1"/>
    </default>
    <default class="utensil">
      <geom contype="4" conaffinity="9" friction="0.6 0.01 0.001" rgba="0.35 0.6 0.9 1"/>
    </default>
    <default class="person">
      <geom contype="8" conaffinity="6" rgba="0.87 0.72 0.6 1"/>
    </default>
    <default class="lip">
      <geom contype="8" conaffinity="4" friction="0.6 0.02 0.001" solref="0.02 1" solimp="0.8 0.95 0.002" rgba="0.8 0.35 0.4 1"/>
    </default>
  </default>

  <worldbody>
    <light pos="0.5 -0.3 2.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="3 3 0.05" rgba="0.9 0.9 0.9 1"/>

    <!-- PR2 base_footprint at the world origin; base_link 0.051 up; torso lift fixed at 0.2 m. -->
    <body name="base_link" pos="0 0 0.051">
      <geom name="base" type="box" size="0.33 0.33 0.12" pos="0 0 0.12" rgba="0.3 0.3 0.3 1" contype="0" conaffinity="0"/>
      <body name="torso_lift_link" pos="-0.05 0 0.939675">
        <inertial pos="-0.1 0 -0.0885" mass="36.248046"
                  fullinertia="2.771653750257 2.510019507959 0.526432355569 0.004284522609 -0.160418504506 0.029664468704"/>
        <geom name="torso" type="box" size="0.1 0.16 0.35" pos="-0.1 0 -0.3" rgba="0.3 0.3 0.3 1" contype="0" conaffinity="0"/>
        <site name="torso_frame" pos="0 0 0" size="0.01"/>

        <body name="r_shoulder_pan_link" pos="0 -0.188 0" gravcomp="1">
          <joint name="r_shoulder_pan_joint" type="hinge" axis="0 0 1" range="-2.2854 0.7146" damping="10"/>
          <inertial pos="-0.001201 0.024513 -0.098231" mass="25.799322"
                    fullinertia="0.866179142480 0.87421714893 0.27353821674 -0.06086507933 -0.12118061183 -0.05886609911"/>
          <geom class="arm" name="shoulder_pan" type="capsule" fromto="0 0 -0.25 0 0 0.05" size="0.09" contype="0" conaffinity="0"/>

          <body name="r_shoulder_lift_link" pos="0.1 0 0" gravcomp="1">
            <joint name="r_shoulder_lift_joint" type="hinge" axis="0 1 0" range="-0.5236 1.3963" damping="10"/>
            <inertial pos="0.02195 -0.02664 -0.03127" mass="2.74988"
                      fullinertia="0.02105584615 0.02127223737 0.01975753814 0.00496704022 -0.00194808955 0.00110425490"/>
            <geom class="arm" name="shoulder_lift" type="sphere" size="0.08" contype="0" conaffinity="0"/>

            <body name="r_upper_arm_roll_link" pos="0 0 0" gravcomp="1">
              <joint name="r_upper_arm_roll_joint" type="hinge" axis="1 0 0" range="-3.9 0.8" damping="0.1" armature="0.01"/>
              <!-- r_upper_arm_link is fixed to the roll link: its inertial lives here. -->
              <inertial pos="0.21398 -0.01621 -0.00020" mass="6.01769"
                        fullinertia="0.01537748957 0.07473670440 0.07608763307 0.00375711247 -0.00070852914 -0.00017936450"/>
              <geom class="arm" name="upper_arm" type="capsule" fromto="0.12 0 0 0.34 0 0" size="0.06"/>

              <body name="r_elbow_flex_link" pos="0.4 0 0" gravcomp="1">
                <joint name="r_elbow_flex_joint" type="hinge" axis="0 1 0" range="-2.3213 0" damping="1"/>
                <inertial pos="0.01014 0.00032 -0.01211" mass="1.90327"
                          fullinertia="0.00346541989 0.00441606455 0.00359156824 0.00004066825 0.00043171614 -0.00003968914"/>
                <geom class="arm" name="elbow" type="sphere" size="0.055"/>

                <body name="r_forearm_roll_link" pos="0 0 0" gravcomp="1">
                  <joint name="r_forearm_roll_joint" type="hinge" axis="1 0 0" damping="0.1" armature="0.01"/>
                  <inertial pos="0.18791 -0.00017 -0.00912" mass="2.57968"
                            fullinertia="0.00364857222 0.01507736897 0.01659310749 0.00005215877 0.00071534842 -0.00001310770"/>
                  <geom class="arm" name="forearm" type="capsule" fromto="0.08 0 0 0.27 0 0" size="0.045"/>

                  <body name="r_wrist_flex_link" pos="0.321 0 0" gravcomp="1">
                    <joint name="r_wrist_flex_joint" type="hinge" axis="0 1 0" range="-2.18 0" damping="0.1"/>
                    <inertial pos="-0.00157 0 -0.00075" mass="0.61402"
                              fullinertia="0.00065165722 0.00019824443 0.00064450498 0.00000028864 0.00000303477 -0.00000022645"/>
                    <geom class="arm" name="wrist_flex" type="sphere" size="0.035"/>

                    <body name="r_wrist_roll_link" pos="0 0 0" gravcomp="1">
                      <joint name="r_wrist_roll_joint" type="hinge" axis="1 0 0" damping="0.1" armature="0.01"/>
                      <!-- r_gripper_palm_link is fixed to the wrist roll link. -->
                      <inertial pos="0.06623 0.00053 -0.00119" mass="0.58007"
                                fullinertia="0.00035223921 0.00067741312 0.00086563316 -0.00001580476 -0.00000091750 -0.00000059554"/>
                      <geom class="arm" name="palm" type="box" size="0.05 0.04 0.025" pos="0.07 0 0"/>
                      <geom class="arm" name="finger_l" type="box" size="0.03 0.008 0.012" pos="0.15 0.018 0"/>
                      <geom class="arm" name="finger_r" type="box" size="0.03 0.008 0.012" pos="0.15 -0.018 0"/>
                      <site name="tool_frame" pos="0.18 0 0" size="0.008"/>
                      <!-- The wrist camera sits above the palm and looks along the spoon (its x axis). -->
                      <site name="wrist_camera" pos="0.05 0 0.06" euler="0 0.5 0" size="0.012" rgba="0.1 0.1 0.1 1"/>

                      <!-- The instrumented utensil, held pitched 0.5 rad down so that a level spoon keeps the
                           wrist off its flex limit at 0; the F/T sensor sits between gripper and handle. -->
                      <body name="utensil" pos="0.16 0 0" euler="0 0.5 0">
                        <inertial pos="0.06 0 0" mass="0.02" diaginertia="0.000001 0.00003 0.00003"/>
                        <site name="ft_sensor" pos="0 0 0" size="0.01" rgba="1 0.6 0 1"/>
                        <geom class="utensil" name="utensil_handle" type="capsule" fromto="0 0 0 0.12 0 0" size="0.006"/>
                        <!-- The bowl (or tines) on a bending neck: the utensil's stiffness, set
                             per utensil at run time, lets a soft spoon give under the lips. -->
                        <body name="utensil_head" pos="0.12 0 0">
                          <joint name="utensil_flex" type="hinge" axis="0 1 0" range="-0.6 0.6" stiffness="4" damping="0.002" armature="0.0001"/>
                          <inertial pos="0.025 0 0" mass="0.01" diaginertia="0.0000005 0.000003 0.000003"/>
                          <geom class="utensil" name="utensil_bowl" type="box" size="0.025 0.018 0.004" pos="0.025 0 0"/>
                          <site name="spoon_bowl" pos="0.025 0 0.006" size="0.006" rgba="1 1 0 1"/>
                          <site name="spoon_tip" pos="0.05 0 0" size="0.005" rgba="1 0 0 1"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- Table and bowl in front of the robot. -->
    <body name="table" pos="0.55 -0.45 0.68">
      <geom name="table_top" type="box" size="0.22 0.35 0.02" rgba="0.6 0.45 0.3 1"/>
    </body>
    <body name="bowl" pos="0.55 -0.72 0.70">
      <geom name="bowl_bottom" type="cylinder" size="0.085 0.004" pos="0 0 0.004" rgba="0.95 0.95 0.95 1"/>
      <geom name="bowl_wall_px" type="box" size="0.004 0.085 0.022" pos="0.085 0 0.022" rgba="0.95 0.95 0.95 1"/>
      <geom name="bowl_wall_nx" type="box" size="0.004 0.085 0.022" pos="-0.085 0 0.022" rgba="0.95 0.95 0.95 1"/>
      <geom name="bowl_wall_py" type="box" size="0.085 0.004 0.022" pos="0 0.085 0.022" rgba="0.95 0.95 0.95 1"/>
      <geom name="bowl_wall_ny" type="box" size="0.085 0.004 0.022" pos="0 -0.085 0.022" rgba="0.95 0.95 0.95 1"/>
      <!-- The food volume: the spoon scoops through it and meets viscous resistance. -->
      <site name="food" type="cylinder" size="0.078 0.014" pos="0 0 0.022" rgba="0.95 0.9 0.7 0.8"/>
    </body>

    <!-- The seated person, facing the robot (-x). The scenario moves `person` to place the mouth. -->
    <body name="person" pos="0.945 -0.35 0.49">
      <geom class="person" name="chair" type="box" size="0.25 0.25 0.02" pos="0.05 0 -0.14" rgba="0.4 0.4 0.5 1" contype="0" conaffinity="0"/>
      <geom class="person" name="person_torso" type="capsule" fromto="0.05 0 -0.1 0.05 0 0.3" size="0.15"/>
      <body name="head" pos="0 0 0.48" gravcomp="1">
        <joint name="head_x" type="slide" axis="1 0 0" range="-0.12 0.12" damping="40"/>
        <joint name="head_y" type="slide" axis="0 1 0" range="-0.12 0.12" damping="40"/>
        <joint name="head_z" type="slide" axis="0 0 1" range="-0.08 0.08" damping="40"/>
        <joint name="neck_yaw" type="hinge" axis="0 0 1" range="-0.8 0.8" damping="2"/>
        <joint name="neck_pitch" type="hinge" axis="0 1 0" range="-0.6 0.6" damping="2"/>
        <joint name="neck_roll" type="hinge" axis="1 0 0" range="-0.5 0.5" damping="2"/>
        <inertial pos="0 0 0" mass="4.5" diaginertia="0.02 0.02 0.015"/>
        <geom class="person" name="head" type="sphere" size="0.09"/>
        <!-- The face around the mouth: chin below, nose above, cheeks to the sides. -->
        <geom class="person" name="chin" type="capsule" fromto="-0.075 -0.03 -0.078 -0.075 0.03 -0.078" size="0.022"/>
        <geom class="person" name="nose" type="sphere" size="0.016" pos="-0.098 0 0.022"/>
        <geom class="person" name="cheek_l" type="capsule" fromto="-0.07 0.056 -0.05 -0.07 0.056 0.0" size="0.02"/>
        <geom class="person" name="cheek_r" type="capsule" fromto="-0.07 -0.056 -0.05 -0.07 -0.056 0.0" size="0.02"/>
        <!-- The mouth target, fixed in the head frame, just inside the lip line. -->
        <site name="mouth" pos="-0.095 0 -0.03" size="0.006" rgba="0 1 0 1"/>
        <body name="upper_lip" pos="-0.105 0 -0.012" gravcomp="1">
          <joint name="upper_lip" type="slide" axis="0 0 1" range="-0.014 0.004" damping="20" stiffness="40"/>
          <inertial pos="0 0 0" mass="0.02" diaginertia="0.000004 0.000004 0.000004"/>
          <geom class="lip" name="upper_lip" type="capsule" fromto="0 -0.022 0 0 0.022 0" size="0.006"/>
        </body>
        <body name="lower_lip" pos="-0.105 0 -0.048" gravcomp="1">
          <joint name="lower_lip" type="slide" axis="0 0 1" range="-0.004 0.014" damping="20" stiffness="40"/>
          <inertial pos="0 0 0" mass="0.02" diaginertia="0.000004 0.000004 0.000004"/>
          <geom class="lip" name="lower_lip" type="capsule" fromto="0 -0.022 0 0 0.022 0" size="0.006"/>
        </body>
      </body>
    </body>

    <!-- Brought in by anomalies: the person's hand, resting beside the lap and moved by
         compliant arm muscles (it presses with stiffness times depth), and an obstacle,
         a mocap body parked far away until it is put on the arm's path. -->
    <body name="hand" pos="0.86 -0.08 0.6" gravcomp="1">
      <joint name="hand_x" type="slide" axis="1 0 0" range="-0.8 0.8" damping="5"/>
      <joint name="hand_y" type="slide" axis="0 1 0" range="-0.8 0.8" damping="5"/>
      <joint name="hand_z" type="slide" axis="0 0 1" range="-0.8 0.8" damping="5"/>
      <inertial pos="0 0 0" mass="0.4" diaginertia="0.0004 0.0004 0.0004"/>
      <geom name="hand" type="capsule" fromto="-0.04 0 0 0.04 0 0" size="0.035" contype="0" conaffinity="6" rgba="0.87 0.72 0.6 1"/>
    </body>
    <body name="obstacle" mocap="true" pos="-3 3 3">
      <geom name="obstacle" type="box" size="0.05 0.05 0.05" contype="1" conaffinity="2" rgba="0.7 0.2 0.2 1"/>
    </body>
  </worldbody>

  <contact>
    <exclude body1="upper_lip" body2="lower_lip"/>
  </contact>

  <actuator>
    <!-- Low-gain joint position servos, as the study's low-gain PID; effort limits from the PR2. -->
    <position name="r_shoulder_pan" joint="r_shoulder_pan_joint" kp="800" kv="40" forcerange="-30 30"/>
    <position name="r_shoulder_lift" joint="r_shoulder_lift_joint" kp="800" kv="40" forcerange="-30 30"/>
    <position name="r_upper_arm_roll" joint="r_upper_arm_roll_joint" kp="300" kv="10" forcerange="-30 30"/>
    <position name="r_elbow_flex" joint="r_elbow_flex_joint" kp="400" kv="15" forcerange="-30 30"/>
    <position name="r_forearm_roll" joint="r_forearm_roll_joint" kp="60" kv="2" forcerange="-30 30"/>
    <position name="r_wrist_flex" joint="r_wrist_flex_joint" kp="60" kv="2" forcerange="-10 10"/>
    <position name="r_wrist_roll" joint="r_wrist_roll_joint" kp="30" kv="1" forcerange="-10 10"/>
    <!-- The person's head posture, held by neck muscles. -->
    <position name="head_x" joint="head_x" kp="1500" kv="80"/>
    <position name="head_y" joint="head_y" kp="1500" kv="80"/>
    <position name="head_z" joint="head_z" kp="1500" kv="80"/>
    <position name="neck_yaw" joint="neck_yaw" kp="40" kv="3"/>
    <position name="neck_pitch" joint="neck_pitch" kp="40" kv="3"/>
    <position name="neck_roll" joint="neck_roll" kp="40" kv="3"/>
    <!-- The person's hand: soft position control, as a relaxed human arm. -->
    <position name="hand_x" joint="hand_x" kp="300" kv="25" forcerange="-20 20"/>
    <position name="hand_y" joint="hand_y" kp="300" kv="25" forcerange="-20 20"/>
    <position name="hand_z" joint="hand_z" kp="300" kv="25" forcerange="-20 20"/>
    <!-- Lip closing forces in newtons (upper lip pushes down, lower lip up). -->
    <motor name="upper_lip" joint="upper_lip" ctrlrange="-8 8"/>
    <motor name="lower_lip" joint="lower_lip" ctrlrange="-8 8"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_sensor"/>
    <torque name="ft_torque" site="ft_sensor"/>
  </sensor>
</mujoco>
