<?xml version="1.0"?>
<!--
  example-arm: a compact bench-top 6-DoF arm carrying a needle, written for rcmcal's plugin
  documentation (geometry invented for the example, kinematics only; every rpy is 0).

    waist        revolute z   base -> 200 mm up
    shoulder     revolute y   50 mm forward, 80 mm up (an offset shoulder)
    elbow        revolute y   upper arm 280 mm
    forearm_roll revolute z   100 mm along the forearm
    wrist_pitch  revolute y   160 mm further (forearm 260 mm in all)
    wrist_roll   revolute z   60 mm to the flange
    holder       fixed        needle holder: 40 mm along the flange axis, 15 mm sideways (y)
    needle       fixed        the 35 mm needle, hub (holder) to tip, along the flange axis

  The tip frame needle_tip has its +z axis along the needle (hub -> tip). At the home pose
  (0, 30, 90, 0, 60, 0) deg the three pitch joints add up to 180 deg: the needle points
  straight down (world -z).
-->
<robot name="example_arm">
  <link name="base_link"/>
  <link name="turret"/>
  <link name="upper_arm"/>
  <link name="forearm"/>
  <link name="wrist"/>
  <link name="wrist_2"/>
  <link name="flange"/>
  <link name="holder_link"/>
  <link name="needle_tip"/>

  <joint name="waist" type="revolute">
    <parent link="base_link"/><child link="turret"/>
    <origin xyz="0 0 0.200" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="50" velocity="2"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/><child link="upper_arm"/>
    <origin xyz="0.050 0 0.080" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.571" upper="2.356" effort="50" velocity="2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0 0 0.280" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.175" upper="2.792" effort="30" velocity="2"/>
  </joint>
  <joint name="forearm_roll" type="revolute">
    <parent link="forearm"/><child link="wrist"/>
    <origin xyz="0 0 0.100" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.142" upper="3.142" effort="10" velocity="3"/>
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist"/><child link="wrist_2"/>
    <origin xyz="0 0 0.160" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.094" upper="2.094" effort="10" velocity="3"/>
  </joint>
  <joint name="wrist_roll" type="revolute">
    <parent link="wrist_2"/><child link="flange"/>
    <origin xyz="0 0 0.060" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283" upper="6.283" effort="10" velocity="3"/>
  </joint>
  <joint name="holder" type="fixed">
    <parent link="flange"/><child link="holder_link"/>
    <origin xyz="0 0.015 0.040" rpy="0 0 0"/>
  </joint>
  <joint name="needle" type="fixed">
    <parent link="holder_link"/><child link="needle_tip"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
  </joint>
</robot>
