<!--
  feedlab feeding scene, the world only: a seated person with a movable head and lips,
  a table and a bowl of food, the person's hand and an obstacle for the anomalies. The
  robot comes from its URDF and robot TOML (assets/robots/), the instrumented utensil
  from the scenario; both are added by the simulator through MuJoCo's model editing API
  (sim/src/robot/build.rs, sim/src/scene/utensil.rs), with the `arm` and `utensil`
  default classes below. Everything a scenario varies (the person's position, the food)
  is set by name at run time, so the values here are nominal defaults.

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

    <!-- Table and bowl in front of the robot, which stands at the origin facing +x. -->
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

</mujoco>
