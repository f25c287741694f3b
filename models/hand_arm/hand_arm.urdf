<?xml version="1.0"?>
<!-- 4-DoF arm like the first four (FSJ) joints of the DLR Hand Arm System
     (Keppler et al. CDC 2016; the dimensions and masses are estimates, all
     listed with their sources in docs/models.md and models/README.md).

     A LEFT arm on a stand. World/stand frame: x forward, y to the left (outward
     for a left arm), z up. The shoulder centre is 1.0 m above the floor; the
     three shoulder axes intersect there (spherical shoulder). Zero position: arm
     hanging straight down, elbow straight.
       shoulder_flexion    axis -y : + raises the arm forward (toward +x)
       shoulder_abduction  axis +x : + raises the arm sideways (toward +y, outward)
       upper_arm_rotation  axis +z (upper-arm long axis, elbow -> shoulder):
                                     + = external rotation (forearm turns outward)
       elbow_flexion       axis -y, 0.31 m below the shoulder: + bends the forearm
                                     forward/up
     Links are solid cylinders of radius 0.05 m; the forearm body also carries
     the hand, a 0.06 m sphere at the forearm tip (0.30 m past the elbow).
     Collision geometry: upper arm, forearm and hand (a swinging mass hits the
     forearm/hand); point contact stiffness 4e5 N/m and Hunt-Crossley
     dissipation 0.2 s/m (a padded arm, Keppler Fig. 5 impact; in series with an
     equal impactor: 2e5 N/m). Adjacent bodies (upper arm/forearm) are not checked by Drake.
     Joints are "continuous" (Drake: RevoluteJoint without position limits);
     effort = the 65 Nm motor limit. No <transmission>: the ej-drake plant adds
     motors/actuators from robot.yaml. -->
<robot name="hand_arm" xmlns:drake="http://drake.mit.edu">
  <material name="stand_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="dlr_blue"><color rgba="0.15 0.35 0.7 1"/></material>
  <material name="light_grey"><color rgba="0.8 0.8 0.82 1"/></material>
  <material name="skin"><color rgba="0.9 0.7 0.55 1"/></material>

  <!-- Stand on the floor; welded to the world by robot.yaml (base_body: stand).
       Visual only (no collision), placed on the torso side (-y). -->
  <link name="stand">
    <visual>
      <origin xyz="0 -0.3 0.01" rpy="0 0 0"/>
      <geometry><box size="0.5 0.5 0.02"/></geometry>
      <material name="stand_grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.3 0.52" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 1.0"/></geometry>
      <material name="stand_grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.19 1.0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.2 0.1"/></geometry>
      <material name="stand_grey"/>
    </visual>
  </link>

  <!-- Shoulder link 1 (flexion stage): 1.5 kg solid cylinder r = 0.05 m,
       L = 0.10 m along y, centred on the shoulder point.
       Ixx = Izz = m (3 r^2 + L^2) / 12 = 0.0021875, Iyy = m r^2 / 2 = 0.001875. -->
  <link name="shoulder_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0021875" iyy="0.001875" izz="0.0021875" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.10"/></geometry>
      <material name="dlr_blue"/>
    </visual>
  </link>

  <!-- Shoulder link 2 (abduction stage): 1.5 kg solid cylinder r = 0.05 m,
       L = 0.10 m along x, centred on the shoulder point.
       Ixx = m r^2 / 2 = 0.001875, Iyy = Izz = m (3 r^2 + L^2) / 12 = 0.0021875. -->
  <link name="shoulder_2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.001875" iyy="0.0021875" izz="0.0021875" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.10"/></geometry>
      <material name="dlr_blue"/>
    </visual>
  </link>

  <!-- Upper arm with the elbow joint: 2.5 kg solid cylinder r = 0.05 m,
       L = 0.31 m from the shoulder to the elbow, CoM at its middle.
       Ixx = Iyy = m (3 r^2 + L^2) / 12 = 0.0215833, Izz = m r^2 / 2 = 0.003125. -->
  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 -0.155" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0215833333" iyy="0.0215833333" izz="0.003125" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.155" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.31"/></geometry>
      <material name="light_grey"/>
    </visual>
    <visual>
      <!-- elbow actuator housing along the elbow axis (y) -->
      <origin xyz="0 0 -0.31" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
      <material name="dlr_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.155" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.31"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.5"/>
        <drake:mu_static value="0.5"/>
        <drake:point_contact_stiffness value="4.0e5"/>
        <drake:hunt_crossley_dissipation value="0.2"/>
      </drake:proximity_properties>
    </collision>
  </link>

  <!-- Forearm with hand: 4.5 kg total = forearm 3.5 kg solid cylinder
       (r = 0.05 m, L = 0.30 m, centre 0.15 m past the elbow) + hand 1.0 kg
       solid sphere (r = 0.06 m) centred at the forearm tip (0.30 m).
       Composite CoM 0.183333 m past the elbow; about it
       Ixx = Iyy = 0.0473775, Izz = 0.005815 (parallel-axis theorem). -->
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.1833333333" rpy="0 0 0"/>
      <mass value="4.5"/>
      <inertia ixx="0.0473775" iyy="0.0473775" izz="0.005815" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.30"/></geometry>
      <material name="light_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.30" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.30"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.5"/>
        <drake:mu_static value="0.5"/>
        <drake:point_contact_stiffness value="4.0e5"/>
        <drake:hunt_crossley_dissipation value="0.2"/>
      </drake:proximity_properties>
    </collision>
    <collision>
      <origin xyz="0 0 -0.30" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.5"/>
        <drake:mu_static value="0.5"/>
        <drake:point_contact_stiffness value="4.0e5"/>
        <drake:hunt_crossley_dissipation value="0.2"/>
      </drake:proximity_properties>
    </collision>
  </link>

  <!-- Hand centre (sphere centre): massless frame for impact/Cartesian use. -->
  <link name="hand"/>
  <joint name="hand_fixed" type="fixed">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0 0 -0.30" rpy="0 0 0"/>
  </joint>

  <joint name="shoulder_flexion" type="continuous">
    <parent link="stand"/>
    <child link="shoulder_1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="65"/>
  </joint>

  <joint name="shoulder_abduction" type="continuous">
    <parent link="shoulder_1"/>
    <child link="shoulder_2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="65"/>
  </joint>

  <joint name="upper_arm_rotation" type="continuous">
    <parent link="shoulder_2"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="65"/>
  </joint>

  <joint name="elbow_flexion" type="continuous">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 -0.31" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="65"/>
  </joint>
</robot>
