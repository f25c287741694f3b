<?xml version="1.0"?>
<!-- Ott, Albu-Schaeffer, Hirzinger (IROS 2006), Sec. IV: planar 3-DoF arm on a
     1-DoF flexible base (every number and its source: docs/models.md and
     models/README.md).

     Plane of motion: world x-z; gravity -z lies in the plane. Every joint axis
     is -y, the normal of the x-z plane seen with x to the right and z up, so a
     positive angle is counter-clockwise in that view (planar-math convention).
       base_joint  at the world origin: the flexible base (passive spring +
                   damper in robot.yaml). The base body is a rotating pedestal;
                   its CoM is on the base axis, so its own weight loads nothing.
       joint1      on the pedestal, 0.5 m above the base axis (estimate; it must
                   be off the base axis, otherwise base and joint 1 rotations
                   would be kinematically identical).
       joint2/3    0.4 m apart; link 3 is 0.2 m long; "ee" is its tip.
     Zero position: arm stretched horizontally along +x.
     Inertia: point masses (4, 4, 2 kg at the middle of links 1, 2 and the end
     of link 3) modelled as tiny spheres with I = 1e-4 kg m^2 about each axis,
     the smallest round value that keeps every rotational inertia valid and
     nonzero; links are otherwise massless. Base: 100 kg m^2 about its axis
     (estimate from zeta = D_b / (2 sqrt(K_b I_b)) = 0.7), mass 50 kg
     (estimate; no effect since the base CoM is on its fixed axis).
     Joints are "continuous" (Drake: RevoluteJoint without position limits).
     No <transmission>: the ej-drake plant adds actuators from robot.yaml. -->
<robot name="flexible_base_arm">
  <material name="floor_grey"><color rgba="0.4 0.4 0.42 1"/></material>
  <material name="base_green"><color rgba="0.2 0.55 0.3 1"/></material>
  <material name="link_grey"><color rgba="0.8 0.8 0.82 1"/></material>
  <material name="mass_red"><color rgba="0.85 0.2 0.15 1"/></material>
  <material name="joint_blue"><color rgba="0.15 0.35 0.7 1"/></material>

  <!-- Ground, welded to the world by robot.yaml (base_body: ground). -->
  <link name="ground">
    <visual>
      <origin xyz="0 0 -0.11" rpy="0 0 0"/>
      <geometry><box size="0.4 0.3 0.02"/></geometry>
      <material name="floor_grey"/>
    </visual>
    <visual>
      <!-- base bearing blocks either side of the pivot -->
      <origin xyz="0 0.09 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.1 0.04 0.1"/></geometry>
      <material name="floor_grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.09 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.1 0.04 0.1"/></geometry>
      <material name="floor_grey"/>
    </visual>
  </link>

  <!-- Flexible base: rotating pedestal, 100 kg m^2 about the base axis. -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="50.0"/>
      <inertia ixx="100.0" iyy="100.0" izz="100.0" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <!-- pivot shaft along the axis -->
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.14"/></geometry>
      <material name="base_green"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.5"/></geometry>
      <material name="base_green"/>
    </visual>
  </link>

  <!-- Link 1 (0.4 m): 4 kg point mass at its middle. -->
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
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

  <!-- Link 2 (0.4 m): 4 kg point mass at its middle. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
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

  <!-- Link 3 (0.2 m): 2 kg point mass at its end. -->
  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.03" length="0.08"/></geometry>
      <material name="joint_blue"/>
    </visual>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.2"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="mass_red"/>
    </visual>
  </link>

  <!-- End effector "ee": tip of link 3, axes parallel to link 3 (x along the link, z in the plane). -->
  <link name="ee"/>

  <joint name="base_joint" type="continuous">
    <parent link="ground"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <joint name="ee_fixed" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
</robot>
