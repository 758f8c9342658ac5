<?xml version="1.0"?>
<!--
  The 5-DoF ophthalmic SRCM robot of the PKC-RCM paper (IEEE Access 2023), kinematics only.
  Three prismatic joints (x, y, z) and two virtual revolute joints theta2 (about world y) and
  theta4. Each of the paper's parameters is its own fixed joint, translating along its own
  axis, so that the analysis sees each one separately:
    d1 = d1.z, d3 = d3.y, o1 = o1.x, l1 = l1.z, o2 = o2.z, d5 = d5.x, l2 = l2.y  (metres)
  Frames are oriented so that a positive value is the paper's positive direction:
    tip = q + (-u c2 + h s2, d3 - d5 s4 + l2 c4, d1 + u s2 + h c2),
    u = d5 c4 + l2 s4 + o1, h = l1 - o2  (paper Eq. 7, corrected: l2*s4 in p_x).
  The needle tip frame's +z axis points along the needle, hub to tip; the needle is 35 mm.
-->
<robot name="eye5dof">
  <link name="base_link"/>
  <link name="x_link"/>
  <link name="y_link"/>
  <link name="z_link"/>
  <link name="d1_link"/>
  <link name="d3_link"/>
  <link name="theta2_link"/>
  <link name="o1_link"/>
  <link name="l1_link"/>
  <link name="o2_link"/>
  <link name="theta4_link"/>
  <link name="d5_link"/>
  <link name="needle_mount"/>
  <link name="needle_tip"/>

  <joint name="x" type="prismatic">
    <parent link="base_link"/><child link="x_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.05" effort="100" velocity="0.05"/>
  </joint>
  <joint name="y" type="prismatic">
    <parent link="x_link"/><child link="y_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="0.05" effort="100" velocity="0.05"/>
  </joint>
  <joint name="z" type="prismatic">
    <parent link="y_link"/><child link="z_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.05" upper="0.05" effort="100" velocity="0.05"/>
  </joint>
  <joint name="d1" type="fixed">
    <parent link="z_link"/><child link="d1_link"/>
    <origin xyz="0 0 0.101" rpy="0 0 0"/>
  </joint>
  <joint name="d3" type="fixed">
    <parent link="d1_link"/><child link="d3_link"/>
    <origin xyz="0 0.0631 0" rpy="0 0 0"/>
  </joint>
  <!-- yaw pi: the frame's x points along world -x, so o1 and d5 are positive -->
  <joint name="theta2" type="revolute">
    <parent link="d3_link"/><child link="theta2_link"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/><axis xyz="0 -1 0"/>
    <limit lower="-0.5235987755982988" upper="0.5235987755982988" effort="10" velocity="1"/>
  </joint>
  <joint name="o1" type="fixed">
    <parent link="theta2_link"/><child link="o1_link"/>
    <origin xyz="0.0045 0 0" rpy="0 0 0"/>
  </joint>
  <!-- roll pi: the next frame's z points down, so o2 acts against l1 (h = l1 - o2) -->
  <joint name="l1" type="fixed">
    <parent link="o1_link"/><child link="l1_link"/>
    <origin xyz="0 0 0.0295" rpy="3.141592653589793 0 0"/>
  </joint>
  <joint name="o2" type="fixed">
    <parent link="l1_link"/><child link="o2_link"/>
    <origin xyz="0 0 0.0177" rpy="0 0 0"/>
  </joint>
  <joint name="theta4" type="revolute">
    <parent link="o2_link"/><child link="theta4_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="-0.5235987755982988" upper="0.5235987755982988" effort="10" velocity="1"/>
  </joint>
  <joint name="d5" type="fixed">
    <parent link="theta4_link"/><child link="d5_link"/>
    <origin xyz="0.0659 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="l2" type="fixed">
    <parent link="d5_link"/><child link="needle_mount"/>
    <origin xyz="0 0.049 0" rpy="0 0 0"/>
  </joint>
  <!-- pitch pi/2: the tip frame's +z is the needle direction (frame x before) -->
  <joint name="needle_axis" type="fixed">
    <parent link="needle_mount"/><child link="needle_tip"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
