<?xml version="1.0"?>
<!--
  AgileX PiPER, written for ReV-ROS from reference/piper/FACTS.md (not a copy of the vendor file).
  * Joint origins and axes of joint1..joint6 are the vendor's kinematic chain.
  * Masses and inertias: the vendor's values for base_link..link6; fingers get box inertias.
  * Geometry: primitive boxes and cylinders sized like the real links (cheap to render and collide).
  * Joint limits: the tighter of the vendor URDF and the SDK (J1 +-150 deg, J2 0..180, J3 -170..0,
    J4 +-100, J5 +-70, J6 +-120); velocity limits from the arm's rated joint speeds.
  * Gripper: two prismatic fingers that open outward symmetrically (each 0..0.04 m along +-x of
    link6), so the driver's single opening value 0..0.08 m is q7 + q8.
  * tcp: fixed frame on link6's z axis at the centre between the finger pads.
-->
<robot name="piper">
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="-0.00974 0.0 0.0410" rpy="0 0 0"/>
      <mass value="0.1624"/>
      <inertia ixx="0.000226593" ixy="-7.34e-08" ixz="2.132e-06" iyy="0.000269448" iyz="8.15e-09" izz="0.000222318"/>
    </inertial>
    <visual><origin xyz="0 0 0.0615" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.123"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0.0615" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.123"/></geometry></collision>
  </link>

  <link name="link1">
    <inertial>
      <origin xyz="0.00131676 0.00031029 -0.00922875" rpy="0 0 0"/>
      <mass value="0.0978680"/>
      <inertia ixx="7.76685e-05" ixy="1.09085e-07" ixz="-1.97481e-06" iyy="9.24968e-05" iyz="9.91285e-07" izz="8.24589e-05"/>
    </inertial>
    <visual><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.06"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.06"/></geometry></collision>
  </link>
  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0.123" rpy="0 0 -1.5708"/>
    <parent link="base_link"/><child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.618" upper="2.618" effort="100" velocity="3.14"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.147616 -0.017426 0.0017595" rpy="0 0 0"/>
      <mass value="0.289571"/>
      <inertia ixx="0.000150113" ixy="8.58975e-05" ixz="-1.07428e-06" iyy="0.00172585" iyz="-9.93705e-07" izz="0.00177446"/>
    </inertial>
    <visual><origin xyz="0.1425 -0.01 0" rpy="0 0 0"/><geometry><box size="0.33 0.055 0.05"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.1425 -0.01 0" rpy="0 0 0"/><geometry><box size="0.30 0.05 0.05"/></geometry></collision>
  </link>
  <joint name="joint2" type="revolute">
    <origin xyz="0 0 0" rpy="1.5708 -0.10095 -1.5708"/>
    <parent link="link1"/><child link="link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.14" effort="100" velocity="3.40"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.0156727 0.104467 0.00050849" rpy="0 0 0"/>
      <mass value="0.290583"/>
      <inertia ixx="0.000221686" ixy="-7.57427e-06" ixz="-6.37e-07" iyy="0.000100859" iyz="-8.16203e-07" izz="0.000241839"/>
    </inertial>
    <visual><origin xyz="0.011 0.115 0" rpy="0 0 0.0876"/><geometry><box size="0.045 0.25 0.045"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.011 0.125 0" rpy="0 0 0.0876"/><geometry><box size="0.04 0.19 0.04"/></geometry></collision>
  </link>
  <joint name="joint3" type="revolute">
    <origin xyz="0.28503 0 0" rpy="0 0 1.3826"/>
    <parent link="link2"/><child link="link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="0" effort="100" velocity="3.14"/>
  </joint>

  <link name="link4">
    <inertial>
      <origin xyz="0.00027646 -0.00102804 -0.00472831" rpy="0 0 0"/>
      <mass value="0.127087"/>
      <inertia ixx="3.82012e-05" ixy="-4.92358e-08" ixz="4.8959e-08" iyy="4.87049e-05" iyz="6.70803e-08" izz="4.10592e-05"/>
    </inertial>
    <visual><origin xyz="0 0 -0.005" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.005" rpy="0 0 0"/><geometry><cylinder radius="0.028" length="0.04"/></geometry></collision>
  </link>
  <joint name="joint4" type="revolute">
    <origin xyz="0.021984 0.25075 0" rpy="-1.5708 0 0"/>
    <parent link="link3"/><child link="link4"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.745" upper="1.745" effort="20" velocity="3.92"/>
  </joint>

  <link name="link5">
    <inertial>
      <origin xyz="8.8226e-05 0.0566829 -0.00196119" rpy="0 0 0"/>
      <mass value="0.144711"/>
      <inertia ixx="4.39644e-05" ixy="-3.59215e-08" ixz="-1.89785e-08" iyy="5.63174e-05" iyz="-2.15408e-07" izz="4.88714e-05"/>
    </inertial>
    <visual><origin xyz="0 0.05 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.03" length="0.09"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0.045 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.026" length="0.06"/></geometry></collision>
  </link>
  <joint name="joint5" type="revolute">
    <origin xyz="0 0 0" rpy="1.5708 -0.087266 0"/>
    <parent link="link4"/><child link="link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.22" upper="1.22" effort="20" velocity="3.92"/>
  </joint>

  <link name="link6">
    <inertial>
      <origin xyz="0 0.00034121 0.0342123" rpy="0 0 0"/>
      <mass value="0.150196"/>
      <inertia ixx="4.31751e-05" ixy="-2.21296e-08" ixz="0" iyy="9.99756e-05" iyz="1.10337e-07" izz="0.000118282"/>
    </inertial>
    <!-- flange and gripper housing: 0 .. 0.085 m along z, 0.11 m wide along the finger axis x -->
    <visual><origin xyz="0 0 0.015" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.03"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.11 0.045 0.05"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0.015" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.03"/></geometry></collision>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><box size="0.11 0.045 0.05"/></geometry></collision>
  </link>
  <joint name="joint6" type="revolute">
    <origin xyz="0 0.091 0.0014165" rpy="-1.5708 -1.5708 0"/>
    <parent link="link5"/><child link="link6"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.094" upper="2.094" effort="20" velocity="3.92"/>
  </joint>

  <!-- fingers: pads 0.010 x 0.020 x 0.050 m, inner faces meet at x = 0 when closed -->
  <link name="link7">
    <inertial>
      <origin xyz="0.005 0 0.11" rpy="0 0 0"/>
      <mass value="0.0265"/>
      <inertia ixx="6.4e-06" iyy="5.7e-06" izz="1.1e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="0.005 0 0.11" rpy="0 0 0"/><geometry><box size="0.01 0.02 0.05"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.005 0 0.11" rpy="0 0 0"/><geometry><box size="0.01 0.02 0.05"/></geometry></collision>
  </link>
  <joint name="joint7" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link6"/><child link="link7"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.05"/>
  </joint>

  <link name="link8">
    <inertial>
      <origin xyz="-0.005 0 0.11" rpy="0 0 0"/>
      <mass value="0.0265"/>
      <inertia ixx="6.4e-06" iyy="5.7e-06" izz="1.1e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="-0.005 0 0.11" rpy="0 0 0"/><geometry><box size="0.01 0.02 0.05"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.005 0 0.11" rpy="0 0 0"/><geometry><box size="0.01 0.02 0.05"/></geometry></collision>
  </link>
  <joint name="joint8" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link6"/><child link="link8"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.05"/>
  </joint>

  <!-- tool centre point: centre between the finger pads, 0.11 m out along link6 z -->
  <link name="tcp">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/><inertia ixx="1e-9" iyy="1e-9" izz="1e-9" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="tcp_joint" type="fixed">
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
    <parent link="link6"/><child link="tcp"/>
  </joint>
</robot>
