<?xml version="1.0"?>
<!-- A UR10e pointing cell like the public UR10e pointing demo's, as `xacro` expands it: the arm, the
     camera mount on wrist_3_link, a RealSense D435 below ref_camera_link and the tooltip.
     Collision geometry: cylinders around the links (a coarse stand-in for the UR meshes), the
     camera's box and the tool's cylinder, for the checks of camtip plan.
     camtip edits only the <origin> of ref_camera_joint and of ur10e_tooltip_joint. -->
<robot name="ur10e_pointing_cell">
  <link name="world"/>
  <link name="base_link">
    <collision><origin xyz="0 0 0.085" rpy="0 0 0"/><geometry><cylinder radius="0.095" length="0.17"/></geometry></collision>
  </link>
  <joint name="world_joint" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.8" rpy="0 0 0"/>
  </joint>

  <!-- UR10e, kinematic constants d1 0.1807, a2 -0.6127, a3 -0.57155, d4 0.17415, d5 0.11985, d6 0.11655 -->
  <link name="shoulder_link">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.18"/></geometry></collision>
    <inertial><mass value="7.369"/><origin xyz="0 0 0"/><inertia ixx="0.0315" ixy="0" ixz="0" iyy="0.0315" iyz="0" izz="0.0219"/></inertial>
  </link>
  <link name="upper_arm_link">
    <collision><origin xyz="-0.306 0 0.175" rpy="0 1.5708 0"/><geometry><cylinder radius="0.06" length="0.5"/></geometry></collision>
    <inertial><mass value="13.051"/><origin xyz="-0.306 0 0.175"/><inertia ixx="0.4218" ixy="0" ixz="0" iyy="0.4218" iyz="0" izz="0.0366"/></inertial>
  </link>
  <link name="forearm_link">
    <collision><origin xyz="-0.286 0 0.049" rpy="0 1.5708 0"/><geometry><cylinder radius="0.05" length="0.45"/></geometry></collision>
    <inertial><mass value="3.989"/><origin xyz="-0.286 0 0.049"/><inertia ixx="0.1110" ixy="0" ixz="0" iyy="0.1110" iyz="0" izz="0.0109"/></inertial>
  </link>
  <link name="wrist_1_link">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.1"/></geometry></collision>
    <inertial><mass value="2.1"/><origin xyz="0 0 0"/><inertia ixx="0.0056" ixy="0" ixz="0" iyy="0.0056" iyz="0" izz="0.0040"/></inertial>
  </link>
  <link name="wrist_2_link">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.1"/></geometry></collision>
    <inertial><mass value="1.98"/><origin xyz="0 0 0"/><inertia ixx="0.0053" ixy="0" ixz="0" iyy="0.0053" iyz="0" izz="0.0040"/></inertial>
  </link>
  <link name="wrist_3_link">
    <collision><origin xyz="0 0 -0.03" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.04"/></geometry></collision>
    <inertial><mass value="0.615"/><origin xyz="0 0 -0.026"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0006"/></inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1807" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.0944"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.0944"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.6127 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.1416"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.57155 0 0.17415" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.1416"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.11985 -2.458164590756244e-11" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.1416"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.11655 -2.390480459346185e-11" rpy="1.570796326589793 3.141592653589793 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.1416"/>
  </joint>

  <!-- The end effector: the camera and tool mount, rotated pi about z on wrist_3_link -->
  <link name="ur10e_d435_mount_link"/>
  <joint name="ur10e_d435_mount_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="ur10e_d435_mount_link"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>

  <!-- The camera: its origin comes from the calibration YAML camera: {x, y, z, roll, pitch, yaw} -->
  <link name="ref_camera_link"/>
  <joint name="ref_camera_joint" type="fixed">
    <parent link="ur10e_d435_mount_link"/>
    <child link="ref_camera_link"/>
    <origin xyz="0.0023 0.1175 -0.0101" rpy="-0.0128 -1.0544 -1.5579"/>
  </joint>

  <!-- RealSense D435 below its reference link: the colour optical frame sits at
       (0.011, 0.033, 0.013) with quaternion (-0.5, 0.5, -0.5, 0.5) -->
  <link name="camera_link">
    <visual><geometry><box size="0.025 0.09 0.025"/></geometry></visual>
    <collision><geometry><box size="0.025 0.09 0.025"/></geometry></collision>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="ref_camera_link"/>
    <child link="camera_link"/>
    <origin xyz="0.011 0 0.013" rpy="0 0 0"/>
  </joint>
  <link name="camera_depth_frame"/>
  <joint name="camera_depth_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_depth_frame"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="camera_depth_optical_frame"/>
  <joint name="camera_depth_optical_joint" type="fixed">
    <parent link="camera_depth_frame"/>
    <child link="camera_depth_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <link name="camera_color_frame"/>
  <joint name="camera_color_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_color_frame"/>
    <origin xyz="0 0.033 0" rpy="0 0 0"/>
  </joint>
  <link name="camera_color_optical_frame"/>
  <joint name="camera_color_optical_joint" type="fixed">
    <parent link="camera_color_frame"/>
    <child link="camera_color_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>

  <!-- The tooltip: (tip_offset_x, tip_offset_y, 0.25 + tip_offset_z) in the mount link -->
  <link name="ur10e_tool_link">
    <visual><geometry><cylinder radius="0.004" length="0.25"/></geometry><origin xyz="0 0 0.125"/></visual>
    <collision><origin xyz="0 0 0.125"/><geometry><cylinder radius="0.004" length="0.25"/></geometry></collision>
  </link>
  <joint name="ur10e_tool_joint" type="fixed">
    <parent link="ur10e_d435_mount_link"/>
    <child link="ur10e_tool_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ur10e_tooltip_link"/>
  <joint name="ur10e_tooltip_joint" type="fixed">
    <parent link="ur10e_tool_link"/>
    <child link="ur10e_tooltip_link"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
</robot>
