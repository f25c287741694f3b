<?xml version="1.0"?>
<!-- 7-DoF arm like the IIT CENTAURO upper-body arm (Giusti et al., T-RO), left arm.
     Kinematics and inertias from the public CENTAURO model
     (ADVRHumanoids/centauro-simulator centauro.urdf), actuator data from the
     paper's Table I; every parameter and its source: docs/models.md and
     models/README.md.

     Frames: torso frame = CENTAURO torso_2 frame (x forward, y left, z up),
     welded to the world by robot.yaml (base_body: torso). Each link frame is its
     joint frame; joint origins are the table's offsets in the parent link frame.
     Joint 1's origin carries the -30 deg yaw; the public URDF also rolls that
     origin by +10 deg and un-rolls it at joint 2, which is equivalent to the
     table's tilted joint-1 axis (0, cos 10deg, sin 10deg) = (0, 0.985, 0.174)
     with an unrolled joint-1 frame (used here, as in the table).
     Zero position: the arm hangs down. Link inertias are the table's principal
     moments about the CoM, with the principal axes taken parallel to the link
     frame (the table gives no products of inertia).
     Joints are "continuous" (Drake: RevoluteJoint without position limits);
     effort/velocity = Table I peak torque / maximum velocity.
     Visuals: cylinders along the joint-to-joint offsets plus actuator housings;
     no collision geometry. No <transmission>: the ej-drake plant adds actuators
     from robot.yaml. -->
<robot name="centauro_arm">
  <material name="torso_grey"><color rgba="0.3 0.3 0.33 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="light"><color rgba="0.85 0.85 0.88 1"/></material>
  <material name="flange"><color rgba="0.9 0.5 0.1 1"/></material>

  <!-- Torso: fixed body, welded to the world (base_body: torso); no inertia needed. -->
  <link name="torso">
    <visual>
      <origin xyz="-0.02 0 0.08" rpy="0 0 0"/>
      <geometry><box size="0.2 0.24 0.34"/></geometry>
      <material name="torso_grey"/>
    </visual>
    <visual>
      <origin xyz="0.023 0.1345 0.117" rpy="-0.9827937232 1.570796327 0"/>
      <geometry><cylinder radius="0.03" length="0.08292767934"/></geometry>
      <material name="torso_grey"/>
    </visual>
  </link>

  <!-- Link 1: after joint 1 (shoulder 1 (yaw-roll)). m = 1.558 kg. -->
  <link name="arm1_1">
    <inertial>
      <origin xyz="-0.003 0.04 0.007" rpy="0 0 0"/>
      <mass value="1.558"/>
      <inertia ixx="0.0032" iyy="0.0028" izz="0.0043" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <!-- actuator housing along the joint axis -->
      <origin xyz="0 0 0" rpy="-1.396263402 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.0455 0.0305 0.0055" rpy="-0.5871843198 -1.45050085 0"/>
      <geometry><cylinder radius="0.035" length="0.1101044958"/></geometry>
      <material name="light"/>
    </visual>
  </link>

  <!-- Link 2: after joint 2 (shoulder 2). m = 1.515 kg. -->
  <link name="arm1_2">
    <inertial>
      <origin xyz="0.051 0 -0.076" rpy="0 0 0"/>
      <mass value="1.515"/>
      <inertia ixx="0.0103" iyy="0.0118" izz="0.0039" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <!-- actuator housing along the joint axis -->
      <origin xyz="0 0 0" rpy="0 -1.570796327 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="light"/>
    </visual>
    <visual>
      <origin xyz="0.0455 0 -0.1095" rpy="0 2.747774612 0"/>
      <geometry><cylinder radius="0.035" length="0.2371539584"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <!-- Link 3: after joint 3 (shoulder 3 (upper-arm rotation)). m = 1.509 kg. -->
  <link name="arm1_3">
    <inertial>
      <origin xyz="0.012 0.003 -0.034" rpy="0 0 0"/>
      <mass value="1.509"/>
      <inertia ixx="0.0047" iyy="0.005" izz="0.0031" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <!-- actuator housing along the joint axis -->
      <origin xyz="0 0 0" rpy="0 3.141592654 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0.02 0.028 -0.037" rpy="-0.5873495989 2.64604098 0"/>
      <geometry><cylinder radius="0.035" length="0.1010544408"/></geometry>
      <material name="light"/>
    </visual>
  </link>

  <!-- Link 4: after joint 4 (elbow). m = 0.963 kg. -->
  <link name="arm1_4">
    <inertial>
      <origin xyz="0.01 -0.03 -0.033" rpy="0 0 0"/>
      <mass value="0.963"/>
      <inertia ixx="0.0026" iyy="0.0023" izz="0.0012" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <!-- actuator housing along the joint axis -->
      <origin xyz="0 0 0" rpy="-1.570796327 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="light"/>
    </visual>
    <visual>
      <origin xyz="-0.0075 -0.028 -0.0305" rpy="0.7280855058 -2.900474975 0"/>
      <geometry><cylinder radius="0.035" length="0.0841546196"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <!-- Link 5: after joint 5 (forearm rotation). m = 1.47 kg. -->
  <link name="arm1_5">
    <inertial>
      <origin xyz="0 0.004 -0.108" rpy="0 0 0"/>
      <mass value="1.47"/>
      <inertia ixx="0.0064" iyy="0.0062" izz="0.0017" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <!-- actuator housing along the joint axis -->
      <origin xyz="0 0 0" rpy="0 3.141592654 0"/>
      <geometry><cylinder radius="0.035" length="0.07"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0.0245 -0.09" rpy="-0.2657819034 3.141592654 0"/>
      <geometry><cylinder radius="0.028" length="0.1865502613"/></geometry>
      <material name="light"/>
    </visual>
  </link>

  <!-- Link 6: after joint 6 (wrist 1). m = 0.947 kg. -->
  <link name="arm1_6">
    <inertial>
      <origin xyz="0 -0.036 -0.081" rpy="0 0 0"/>
      <mass value="0.947"/>
      <inertia ixx="0.0037" iyy="0.0034" izz="0.0011" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <!-- actuator housing along the joint axis -->
      <origin xyz="0 0 0" rpy="-1.570796327 0 0"/>
      <geometry><cylinder radius="0.035" length="0.07"/></geometry>
      <material name="light"/>
    </visual>
    <visual>
      <origin xyz="0 -0.0245 -0.0845" rpy="0.2822028398 3.141592654 0"/>
      <geometry><cylinder radius="0.028" length="0.1759602228"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <!-- Link 7: after joint 7 (wrist 2 (flange rotation)). m = 0.56 kg. -->
  <link name="arm1_7">
    <inertial>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <mass value="0.56"/>
      <inertia ixx="0.00044" iyy="0.00044" izz="0.00044" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <!-- actuator housing along the joint axis -->
      <origin xyz="0 0 0" rpy="0 3.141592654 0"/>
      <geometry><cylinder radius="0.035" length="0.07"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <!-- flange disk -->
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
      <material name="flange"/>
    </visual>
  </link>

  <!-- End effector "arm_ee": the flange, at the joint-7 frame origin (the wrist
       joint-6 to joint-7 offset is 0.169 m, the table's "wrist to flange 0.17 m"),
       axes of the arm1_7 frame (z points back up the arm at zero position). -->
  <link name="arm_ee"/>
  <joint name="arm_ee_fixed" type="fixed">
    <parent link="arm1_7"/>
    <child link="arm_ee"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <joint name="j_arm1_1" type="continuous">
    <parent link="torso"/>
    <child link="arm1_1"/>
    <origin xyz="0.046 0.169 0.117" rpy="0 0 -0.5235987756"/>
    <axis xyz="0 0.984807753 0.1736481777"/>
    <limit effort="147" velocity="5.7"/>
  </joint>

  <joint name="j_arm1_2" type="continuous">
    <parent link="arm1_1"/>
    <child link="arm1_2"/>
    <origin xyz="-0.091 0.061 0.011" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit effort="147" velocity="5.7"/>
  </joint>

  <joint name="j_arm1_3" type="continuous">
    <parent link="arm1_2"/>
    <child link="arm1_3"/>
    <origin xyz="0.091 0 -0.219" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="147" velocity="8.2"/>
  </joint>

  <joint name="j_arm1_4" type="continuous">
    <parent link="arm1_3"/>
    <child link="arm1_4"/>
    <origin xyz="0.04 0.056 -0.074" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="147" velocity="8.2"/>
  </joint>

  <joint name="j_arm1_5" type="continuous">
    <parent link="arm1_4"/>
    <child link="arm1_5"/>
    <origin xyz="-0.015 -0.056 -0.061" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="55" velocity="11.6"/>
  </joint>

  <joint name="j_arm1_6" type="continuous">
    <parent link="arm1_5"/>
    <child link="arm1_6"/>
    <origin xyz="0 0.049 -0.18" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="55" velocity="11.6"/>
  </joint>

  <joint name="j_arm1_7" type="continuous">
    <parent link="arm1_6"/>
    <child link="arm1_7"/>
    <origin xyz="0 -0.049 -0.169" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="27" velocity="20.3"/>
  </joint>

</robot>
