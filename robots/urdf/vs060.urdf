<?xml version="1.0"?>
<!--
  DENSO VS060 6-DoF arm (public joint geometry of the manufacturer's ROS description, all rpy 0)
  with a needle holder, kinematics only. Joint origins are moved along their own rotation axes
  where that leaves the kinematics unchanged, so that each of the paper's Table 2 lengths is
  one URDF quantity:
    d1 = joint_1.z  345 mm  base to shoulder (public: J1 z 181.5 + J2 z 163.5)
    d2 = joint_3.z  305 mm  upper arm
    d3 = joint_5.z  300 mm  forearm (public: J4 z 164.5 + J5 z 135.5)
    d5 = joint_4.x  -10 mm  forearm offset (public: J4 x -10)
    d4 = joint_6.z   70 mm  wrist to flange, along the flange axis
    d6 = holder_d6.x 50 mm  needle holder, along the needle
    d7 = holder_d7.y 10 mm  needle holder, sideways
  The needle (35 mm, hub to tip) continues along the tool x axis; the tip frame's +z axis
  points along the needle. At the home pose (0, 20, 100, 0, -30, 0) deg the flange axis points
  along world +x and the needle along world -z.
  Velocity limits are DENSO's (its ROS description): 225, 150, 163.8, 225, 173.1 and 360 deg/s.
-->
<robot name="vs060">
  <link name="base_link"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="holder_1"/>
  <link name="holder_2"/>
  <link name="needle_tip"/>

  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.345" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100" velocity="3.9269908169872414"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100" velocity="2.6179938779914944"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 0.305" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.181661564992912" upper="2.705260340591211" effort="100" velocity="2.858849314766712"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="-0.010 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-4.71238898038469" upper="4.71238898038469" effort="100" velocity="3.9269908169872414"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0 0.300" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100" velocity="3.0211649352021843"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0 0 0.070" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="6.283185307179586"/>
  </joint>
  <joint name="holder_d6" type="fixed">
    <parent link="link_6"/><child link="holder_1"/>
    <origin xyz="0.050 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="holder_d7" type="fixed">
    <parent link="holder_1"/><child link="holder_2"/>
    <origin xyz="0 0.010 0" rpy="0 0 0"/>
  </joint>
  <joint name="needle" type="fixed">
    <parent link="holder_2"/><child link="needle_tip"/>
    <origin xyz="0.035 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
