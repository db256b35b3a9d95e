<?xml version="1.0"?>
<!--
  ABB IRB6600-225/2.55, written for dvc_pin from the facts in robots/irb6600/README.md.
  Kinematics: ROS-Industrial joint convention (every joint origin has rpy = 0).
  Geometry: primitives sized to enclose each link's envelope box (no meshes).
  Units: metres, radians, rad/s.
-->
<robot name="irb6600">
  <material name="abb_orange"><color rgba="1.0 0.43 0.0 1.0"/></material>
  <material name="abb_grey"><color rgba="0.35 0.35 0.38 1.0"/></material>
  <material name="flange_black"><color rgba="0.1 0.1 0.1 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="-0.163 0 0.185" rpy="0 0 0"/>
      <geometry><box size="1.156 0.81 0.37"/></geometry>
      <material name="abb_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.163 0 0.185" rpy="0 0 0"/>
      <geometry><box size="1.156 0.81 0.37"/></geometry>
    </collision>
  </link>

  <link name="link_1">
    <visual>
      <origin xyz="0.109 -0.032 -0.158" rpy="0 0 0"/>
      <geometry><box size="0.94 0.866 0.836"/></geometry>
      <material name="abb_orange"/>
    </visual>
    <collision>
      <origin xyz="0.109 -0.032 -0.158" rpy="0 0 0"/>
      <geometry><box size="0.94 0.866 0.836"/></geometry>
    </collision>
  </link>

  <link name="link_2">
    <visual>
      <origin xyz="0 -0.2105 0.54" rpy="0 0 0"/>
      <geometry><box size="0.45 0.469 1.408"/></geometry>
      <material name="abb_orange"/>
    </visual>
    <collision>
      <origin xyz="0 -0.2105 0.54" rpy="0 0 0"/>
      <geometry><box size="0.45 0.469 1.408"/></geometry>
    </collision>
  </link>

  <link name="link_3">
    <visual>
      <origin xyz="-0.033 0.0285 0.0935" rpy="0 0 0"/>
      <geometry><box size="0.546 0.641 0.603"/></geometry>
      <material name="abb_orange"/>
    </visual>
    <collision>
      <origin xyz="-0.033 0.0285 0.0935" rpy="0 0 0"/>
      <geometry><box size="0.546 0.641 0.603"/></geometry>
    </collision>
  </link>

  <link name="link_4">
    <visual>
      <origin xyz="0.753 -0.0045 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.235" length="1.066"/></geometry>
      <material name="abb_orange"/>
    </visual>
    <collision>
      <origin xyz="0.753 -0.0045 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.235" length="1.066"/></geometry>
    </collision>
  </link>

  <link name="link_5">
    <visual>
      <origin xyz="0.019 0 0" rpy="0 0 0"/>
      <geometry><box size="0.308 0.212 0.226"/></geometry>
      <material name="abb_orange"/>
    </visual>
    <collision>
      <origin xyz="0.019 0 0" rpy="0 0 0"/>
      <geometry><box size="0.308 0.212 0.226"/></geometry>
    </collision>
  </link>

  <link name="link_6">
    <visual>
      <origin xyz="-0.0185 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.11" length="0.057"/></geometry>
      <material name="flange_black"/>
    </visual>
    <collision>
      <origin xyz="-0.0185 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.11" length="0.057"/></geometry>
    </collision>
  </link>

  <link name="tool0"/>

  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.780" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" velocity="1.74533" effort="0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0.320 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.13446" upper="1.39626" velocity="1.57080" effort="0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 1.075" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="1.04720" velocity="1.57080" effort="0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0 0 0.200" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-5.23599" upper="5.23599" velocity="2.61799" effort="0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="1.142 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.09440" upper="2.09440" velocity="2.09440" effort="0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0.200 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-5.23599" upper="5.23599" velocity="3.31613" effort="0"/>
  </joint>
  <joint name="joint_6-tool0" type="fixed">
    <parent link="link_6"/><child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
