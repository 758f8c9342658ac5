<?xml version="1.0"?>
<package format="3">
  <name>demo_description</name>
  <version>0.1.0</version>
  <description>A small 6-joint arm with a two-finger gripper, written for rcmcal's tests.</description>
  <maintainer email="maintainers@example.org">rcmcal</maintainer>
  <license>MIT</license>
</package>
