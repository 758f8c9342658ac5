<?xml version="1.0"?>
<!-- A 6-joint arm with a gripper, written for rcmcal's tests (MIT, like rcmcal): macros, args,
     an include through $(find ...), a mimic finger and a namespaced attribute. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="demo_arm">
  <xacro:arg name="tool_length" default="0.1"/>
  <xacro:arg name="prefix" default=""/>
  <xacro:property name="prefix" value="$(arg prefix)"/>
  <xacro:property name="pi" value="3.141592653589793"/>

  <xacro:macro name="segment" params="index parent axis z limit:=${pi}">
    <link name="${prefix}link_${index}"/>
    <joint name="${prefix}joint_${index}" type="revolute">
      <parent link="${parent}"/>
      <child link="${prefix}link_${index}"/>
      <origin xyz="0 0 ${z}" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
      <limit lower="${-limit}" upper="${limit}" effort="50" velocity="2.0"/>
    </joint>
  </xacro:macro>

  <link name="${prefix}base_link"/>
  <xacro:segment index="1" parent="${prefix}base_link" axis="0 0 1" z="0.2"/>
  <xacro:segment index="2" parent="${prefix}link_1" axis="0 1 0" z="0.1" limit="2.0"/>
  <xacro:segment index="3" parent="${prefix}link_2" axis="0 1 0" z="0.3" limit="2.5"/>
  <xacro:segment index="4" parent="${prefix}link_3" axis="0 0 1" z="0.25"/>
  <xacro:segment index="5" parent="${prefix}link_4" axis="0 1 0" z="0.1" limit="2.0"/>
  <xacro:segment index="6" parent="${prefix}link_5" axis="0 0 1" z="0.08"/>

  <xacro:include filename="$(find demo_description)/urdf/gripper.xacro"/>
  <xacro:gripper parent="${prefix}link_6" tool_length="$(arg tool_length)"/>
</robot>
