<?xml version="1.0" ?>
<robot name="PSM1" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!--
    Classic PSM1 entry point.
    arg instrument: last 6 digits of instrument model number (default: 400006)
    arm placed at a typical setup position; adjust xyz/rpy for your rig.
  -->
  <xacro:arg name="instrument" default="400006"/>
  <xacro:arg name="is_virtual" default="false"/>
  <xacro:arg name="parent_link_" default="world"/>
  <xacro:property name="parent_link" value="$(arg parent_link_)"/>

  <xacro:include filename="$(find dvrk_model)/urdf/Classic/PSM_base.urdf.xacro"/>
  <xacro:include filename="$(find dvrk_model)/urdf/common/instrument.urdf.xacro"/>

  <link name="${parent_link}"/>

  <xacro:base prefix="PSM1_"
                  parent_link="${parent_link}"
                  xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>

  <xacro:instrument prefix="PSM1_"
                        instrument="$(arg instrument)"
                        is_virtual="$(arg is_virtual)"/>

</robot>
