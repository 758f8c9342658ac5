<?xml version="1.0"?>

<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
    <!-- robot as extracted via https://github.com/syuntoku14/fusion2urdf -->
    <xacro:macro name="med7"
        params="robot_name:=^|lbr mode:=^|mock system_config_path:=^|'$(find lbr_description)/ros2_control/lbr_system_config.yaml'">

        <!-- includes -->
        <xacro:include filename="$(find lbr_description)/gazebo/lbr_gazebo.xacro" />
        <xacro:include filename="$(find lbr_description)/ros2_control/lbr_system_interface.xacro" />

        <!-- joint limits via yaml -->
        <xacro:property name="joint_limits_path"
            value="$(find lbr_description)/urdf/med7/joint_limits.yaml" />
        <xacro:property name="joint_limits" value="${xacro.load_yaml(joint_limits_path)}" />

        <!-- constants -->
        <xacro:property name="PI" value="3.1415926535897931" />
        <xacro:property name="joint_damping" value="10.0" />
        <xacro:property name="joint_friction" value="0.1" />

        <!-- macros for gazebo / mock / hardware -->
        <xacro:lbr_gazebo robot_name="${robot_name}" />
        <xacro:lbr_system_interface
            robot_name="${robot_name}"
            mode="${mode}"
            joint_limits="${joint_limits}"
            system_config_path="${system_config_path}" />

        <!-- properties -->
        <link name="${robot_name}_link_0">
            <inertial>
                <origin rpy="0 0 0" xyz="-0.001896 0.0 0.076263" />
                <mass value="7.143112" />
                <inertia ixx="0.038694" ixy="0.0" ixz="-0.000686" iyy="0.039461" iyz="0.0"
                    izz="0.054387" />
            </inertial>
            <visual>
                <origin rpy="0 0 0" xyz="0 0 0" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/visual/link_0.dae" />
                </geometry>
            </visual>
            <collision>
                <origin rpy="0 0 0" xyz="0 0 0" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/collision/link_0.stl" />
                </geometry>
            </collision>
        </link>

        <joint name="${robot_name}_A1" type="revolute">
            <origin rpy="0 0 0" xyz="0.0 0.0 0.1475" />
            <parent link="${robot_name}_link_0" />
            <child link="${robot_name}_link_1" />
            <axis xyz="0.0 0.0 1.0" />
            <limit
                effort="${joint_limits['A1']['effort']}"
                lower="${joint_limits['A1']['lower'] * PI / 180}"
                upper="${joint_limits['A1']['upper'] * PI / 180}"
                velocity="${joint_limits['A1']['velocity'] * PI / 180}" />
            <dynamics damping="${joint_damping}" friction="${joint_friction}" />
        </joint>

        <link name="${robot_name}_link_1">
            <inertial>
                <origin rpy="0 0 0" xyz="0.0 -0.034819  0.123299" />
                <mass value="3.271499" />
                <inertia ixx="0.020611" ixy="0.0" ixz="0.0" iyy="0.019667" iyz="0.00366"
                    izz="0.00729" />
            </inertial>
            <visual>
                <origin rpy="0 0 0" xyz="0.0 0.0 -0.1475" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/visual/link_1.dae" />
                </geometry>
            </visual>
            <collision>
                <origin rpy="0 0 0" xyz="0.0 0.0 -0.1475" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/collision/link_1.stl" />
                </geometry>
            </collision>
        </link>

        <joint name="${robot_name}_A2" type="revolute">
            <origin rpy="0 0 0" xyz="0.0 -0.0105 0.1925" />
            <parent link="${robot_name}_link_1" />
            <child link="${robot_name}_link_2" />
            <axis xyz="0.0 1.0 0.0" />
            <limit
                effort="${joint_limits['A2']['effort']}"
                lower="${joint_limits['A2']['lower'] * PI / 180}"
                upper="${joint_limits['A2']['upper'] * PI / 180}"
                velocity="${joint_limits['A2']['velocity'] * PI / 180}" />
            <dynamics damping="${joint_damping}" friction="${joint_friction}" />
        </joint>

        <link name="${robot_name}_link_2">
            <inertial>
                <origin rpy="0 0 0" xyz="0.0 0.039793 0.086944" />
                <mass value="3.886413" />
                <inertia ixx="0.030552" ixy="0.0" ixz="0.0" iyy="0.028995" iyz="0.005676"
                    izz="0.009317" />
            </inertial>
            <visual>
                <origin rpy="0 0 0" xyz="0.0 0.0105 -0.34" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/visual/link_2.dae" />
                </geometry>
            </visual>
            <collision>
                <origin rpy="0 0 0" xyz="0.0 0.0105 -0.34" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/collision/link_2.stl" />
                </geometry>
            </collision>
        </link>

        <joint name="${robot_name}_A3" type="revolute">
            <origin rpy="0 0 0" xyz="0.0 0.0105 0.2075" />
            <parent link="${robot_name}_link_2" />
            <child link="${robot_name}_link_3" />
            <axis xyz="0.0 0.0 1.0" />
            <limit
                effort="${joint_limits['A3']['effort']}"
                lower="${joint_limits['A3']['lower'] * PI / 180}"
                upper="${joint_limits['A3']['upper'] * PI / 180}"
                velocity="${joint_limits['A3']['velocity'] * PI / 180}" />
            <dynamics damping="${joint_damping}" friction="${joint_friction}" />
        </joint>

        <link name="${robot_name}_link_3">
            <inertial>
                <origin rpy="0 0 0" xyz="0.0 0.034819  0.123299" />
                <mass value="3.271499" />
                <inertia ixx="0.020611" ixy="0.0" ixz="0.0" iyy="0.019667" iyz="-0.00366"
                    izz="0.00729" />
            </inertial>
            <visual>
                <origin rpy="0 0 0" xyz="0.0 0.0 -0.5475" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/visual/link_3.dae" />
                </geometry>
            </visual>
            <collision>
                <origin rpy="0 0 0" xyz="0.0 0.0 -0.5475" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/collision/link_3.stl" />
                </geometry>
            </collision>
        </link>

        <joint name="${robot_name}_A4" type="revolute">
            <origin rpy="0 0 0" xyz="0.0 0.0105 0.1925" />
            <parent link="${robot_name}_link_3" />
            <child link="${robot_name}_link_4" />
            <axis xyz="0.0 -1.0 0.0" />
            <limit
                effort="${joint_limits['A4']['effort']}"
                lower="${joint_limits['A4']['lower'] * PI / 180}"
                upper="${joint_limits['A4']['upper'] * PI / 180}"
                velocity="${joint_limits['A4']['velocity'] * PI / 180}" />
            <dynamics damping="${joint_damping}" friction="${joint_friction}" />
        </joint>

        <link name="${robot_name}_link_4">
            <inertial>
                <origin rpy="0 0 0" xyz="0.0 -0.039793  0.086944" />
                <mass value="3.886411" />
                <inertia ixx="0.030547" ixy="0.0" ixz="0.0" iyy="0.028993" iyz="-0.005676"
                    izz="0.009313" />
            </inertial>
            <visual>
                <origin rpy="0 0 0" xyz="0.0 -0.0105 -0.74" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/visual/link_4.dae" />
                </geometry>
            </visual>
            <collision>
                <origin rpy="0 0 0" xyz="0.0 -0.0105 -0.74" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/collision/link_4.stl" />
                </geometry>
            </collision>
        </link>

        <joint name="${robot_name}_A5" type="revolute">
            <origin rpy="0 0 0" xyz="0.0 -0.0105 0.2075" />
            <parent link="${robot_name}_link_4" />
            <child link="${robot_name}_link_5" />
            <axis xyz="0.0 0.0 1.0" />
            <limit
                effort="${joint_limits['A5']['effort']}"
                lower="${joint_limits['A5']['lower'] * PI / 180}"
                upper="${joint_limits['A5']['upper'] * PI / 180}"
                velocity="${joint_limits['A5']['velocity'] * PI / 180}" />
            <dynamics damping="${joint_damping}" friction="${joint_friction}" />
        </joint>

        <link name="${robot_name}_link_5">
            <inertial>
                <origin rpy="0 0 0" xyz="0.0 -0.029824 0.076267" />
                <mass value="1.474048" />
                <inertia ixx="0.008179" ixy="0.0" ixz="0.0" iyy="0.006879" iyz="0.002704"
                    izz="0.003709" />
            </inertial>
            <visual>
                <origin rpy="0 0 0" xyz="0.0 0.0 -0.9475" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/visual/link_5.dae" />
                </geometry>
            </visual>
            <collision>
                <origin rpy="0 0 0" xyz="0.0 0.0 -0.9475" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/collision/link_5.stl" />
                </geometry>
            </collision>
        </link>

        <joint name="${robot_name}_A6" type="revolute">
            <origin rpy="0 0 0" xyz="0.0 -0.0707 0.1925" />
            <parent link="${robot_name}_link_5" />
            <child link="${robot_name}_link_6" />
            <axis xyz="0.0 1.0 0.0" />
            <limit
                effort="${joint_limits['A6']['effort']}"
                lower="${joint_limits['A6']['lower'] * PI / 180}"
                upper="${joint_limits['A6']['upper'] * PI / 180}"
                velocity="${joint_limits['A6']['velocity'] * PI / 180}" />
            <dynamics damping="${joint_damping}" friction="${joint_friction}" />
        </joint>

        <link name="${robot_name}_link_6">
            <inertial>
                <origin rpy="0 0 0" xyz="-1.000e-06 7.102e-02 4.953e-03" />
                <mass value="2.316911" />
                <inertia ixx="0.006813" ixy="0.0" ixz="0.0" iyy="0.006559" iyz="0.0003"
                    izz="0.004462" />
            </inertial>
            <visual>
                <origin rpy="0 0 0" xyz="0.0 0.0707 -1.14" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/visual/link_6.dae" />
                </geometry>
            </visual>
            <collision>
                <origin rpy="0 0 0" xyz="0.0 0.0707 -1.14" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/collision/link_6.stl" />
                </geometry>
            </collision>
        </link>

        <joint name="${robot_name}_A7" type="revolute">
            <origin rpy="0 0 0" xyz="0.0 0.0707 0.091" />
            <parent link="${robot_name}_link_6" />
            <child link="${robot_name}_link_7" />
            <axis xyz="0.0 0.0 1.0" />
            <limit
                effort="${joint_limits['A7']['effort']}"
                lower="${joint_limits['A7']['lower'] * PI / 180}"
                upper="${joint_limits['A7']['upper'] * PI / 180}"
                velocity="${joint_limits['A7']['velocity'] * PI / 180}" />
            <dynamics damping="${joint_damping}" friction="${joint_friction}" />
        </joint>

        <link name="${robot_name}_link_7">
            <inertial>
                <origin rpy="0 0 0" xyz="3.0000e-06 -2.0000e-06 1.3782e-02" />
                <mass value="0.250108" />
                <inertia ixx="0.000165" ixy="0.0" ixz="0.0" iyy="0.000165" iyz="0.0" izz="0.000288" />
            </inertial>
            <visual>
                <origin rpy="0 0 0" xyz="0.0 0.0 -1.231" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/visual/link_7.dae" />
                </geometry>
            </visual>
            <collision>
                <origin rpy="0 0 0" xyz="0.0 0.0 -1.231" />
                <geometry>
                    <mesh filename="package://lbr_description/meshes/med7/collision/link_7.stl" />
                </geometry>
            </collision>
        </link>

        <joint name="${robot_name}_joint_ee" type="fixed">
            <parent link="${robot_name}_link_7" />
            <child link="${robot_name}_link_ee" />
            <origin xyz="0 0 0.035" rpy="0 0 0" />
        </joint>

        <link name="${robot_name}_link_ee">
        </link>
    </xacro:macro>
</robot>