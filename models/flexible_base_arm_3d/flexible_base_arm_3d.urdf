<?xml version="1.0"?>
<!-- A spatial 6-DoF rigid arm on a 2-DoF flexible base: the 3-D counterpart of
     flexible_base_arm for Ott's 6-D task (controllers/ott.py, task: spatial).
     Illustrative estimates (models/README.md section 5), not a real robot.

       base_roll   (world x) and base_pitch (world y) at the world origin: the
                   flexible base, passive springs + dampers in robot.yaml.
                   Two pedestal bodies, 50 kg and 100 kg m^2 about every axis each
                   (the planar model's base), CoM on the base axes.
       arm         0.5 m above the base axes: j1 yaw (z), j2 shoulder pitch (y),
                   j3 elbow pitch (y), j4 forearm roll (x), j5 wrist pitch (y),
                   j6 flange roll (x). j1 to j2 0.1 m, upper arm and forearm
                   0.4 m, then 0.1 m each from j4 to j5, j5 to j6 and j6 to
                   "ee". At zero the arm is stretched along +x.
       inertia     4, 4, 2, 0.5, 0.5 kg at the middle of upper arm, forearm, the
                   wrist and flange bodies, j1 body 2 kg on the yaw axis;
                   rotational inertia 5e-3 kg m^2 about every axis for each (a
                   4 kg sphere of 0.05 m radius has 4e-3; the wrist and flange
                   bodies carry a tool). Smaller wrist inertias make the 6-D
                   loop's rotational damping a 4000/s mode: a stiff ODE.
     Joints are "continuous" (Drake: RevoluteJoint without position limits).
     No <transmission>: the ej-drake plant adds actuators from robot.yaml. -->
<robot name="flexible_base_arm_3d">
  <material name="floor_grey"><color rgba="0.4 0.4 0.42 1"/></material>
  <material name="base_green"><color rgba="0.2 0.55 0.3 1"/></material>
  <material name="link_grey"><color rgba="0.8 0.8 0.82 1"/></material>
  <material name="mass_red"><color rgba="0.85 0.2 0.15 1"/></material>
  <material name="joint_blue"><color rgba="0.15 0.35 0.7 1"/></material>
  <link name="ground">
    <visual>
      <origin xyz="0 0 -0.11" rpy="0 0 0"/>
      <geometry><box size="0.5 0.5 0.02"/></geometry>
      <material name="floor_grey"/>
    </visual>
  </link>
  <link name="base_outer">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="50.0"/>
      <inertia ixx="100.0" iyy="100.0" izz="100.0" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.16"/></geometry>
      <material name="base_green"/>
    </visual>
  </link>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="50.0"/>
      <inertia ixx="100.0" iyy="100.0" izz="100.0" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.16"/></geometry>
      <material name="base_green"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.5"/></geometry>
      <material name="base_green"/>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="joint_blue"/>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.03" length="0.08"/></geometry>
      <material name="joint_blue"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.4"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="mass_red"/>
    </visual>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.03" length="0.08"/></geometry>
      <material name="joint_blue"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.4"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="mass_red"/>
    </visual>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.1"/></geometry>
      <material name="link_grey"/>
    </visual>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.025" length="0.06"/></geometry>
      <material name="joint_blue"/>
    </visual>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.1"/></geometry>
      <material name="link_grey"/>
    </visual>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.1"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual>
      <origin xyz="0.1 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.01 0.01 0.04"/></geometry>
      <material name="mass_red"/>
    </visual>
  </link>
  <!-- End effector "ee": 0.1 m past joint 6 along its axis (x along the flange). -->
  <link name="ee"/>
  <joint name="base_roll" type="continuous">
    <parent link="ground"/>
    <child link="base_outer"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="base_pitch" type="continuous">
    <parent link="base_outer"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="j1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="j2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="j3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="j5" type="continuous">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="j6" type="continuous">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="ee_joint" type="fixed">
    <parent link="link6"/>
    <child link="ee"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
</robot>
