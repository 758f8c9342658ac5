<?xml version="1.0"?>
<!-- The demo arm's gripper: a flange, a TCP frame and two fingers (the second mimics the first). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" xmlns:drake="http://drake.mit.edu">
  <xacro:macro name="gripper" params="parent tool_length">
    <link name="${prefix}flange"/>
    <joint name="${prefix}flange_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}flange"/>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
    </joint>
    <link name="${prefix}hand"/>
    <joint name="${prefix}hand_joint" type="fixed">
      <parent link="${prefix}flange"/>
      <child link="${prefix}hand"/>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
    </joint>
    <link name="${prefix}tcp"/>
    <joint name="${prefix}tcp_joint" type="fixed" drake:note="the tool centre point">
      <parent link="${prefix}hand"/>
      <child link="${prefix}tcp"/>
      <origin xyz="0 0 ${tool_length}" rpy="0 0 0"/>
    </joint>
    <link name="${prefix}left_finger"/>
    <joint name="${prefix}finger_joint1" type="prismatic">
      <parent link="${prefix}hand"/>
      <child link="${prefix}left_finger"/>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
    </joint>
    <link name="${prefix}right_finger"/>
    <joint name="${prefix}finger_joint2" type="prismatic">
      <parent link="${prefix}hand"/>
      <child link="${prefix}right_finger"/>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <axis xyz="0 -1 0"/>
      <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
      <mimic joint="${prefix}finger_joint1"/>
    </joint>
  </xacro:macro>
</robot>
