<?xml version="1.0"?>
<robot name="stanford_arm">
  <link name="base_link"/>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1_joint"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="200" velocity="6"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_1_joint">
    <visual>
      <origin xyz="0 0 0.20599999999999999" rpy="0 0 0"/>
      <geometry><cylinder radius="0.050000000000000003" length="0.41199999999999998"/></geometry>
    </visual>
  </link>
  <joint name="link_1_dh_offset" type="fixed">
    <parent link="link_1_joint"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.41199999999999998" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0.017500000000000002 -0.1105" rpy="0 0 0"/>
      <mass value="9.2899999999999991"/>
      <inertia ixx="0.27600000000000002" ixy="0" ixz="0" iyy="0.255" iyz="0" izz="0.070999999999999994"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2_joint"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="200" velocity="6"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_2_joint">
    <visual>
      <origin xyz="0 0 0.076999999999999999" rpy="0 0 0"/>
      <geometry><cylinder radius="0.050000000000000003" length="0.154"/></geometry>
    </visual>
  </link>
  <joint name="link_2_dh_offset" type="fixed">
    <parent link="link_2_joint"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.154" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0 -0.10539999999999999 0" rpy="0 0 0"/>
      <mass value="5.0099999999999998"/>
      <inertia ixx="0.108" ixy="0" ixz="0" iyy="0.017999999999999999" iyz="0" izz="0.10000000000000001"/>
    </inertial>
  </link>
  <joint name="joint_3" type="prismatic">
    <parent link="link_2"/>
    <child link="link_3_joint"/>
    <origin xyz="0 0 0" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.30480000000000002" upper="1.27" effort="400" velocity="3"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_3_joint"/>
  <joint name="link_3_dh_offset" type="fixed">
    <parent link="link_3_joint"/>
    <child link="link_3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 -0.64470000000000005" rpy="0 0 0"/>
      <mass value="4.25"/>
      <inertia ixx="2.5099999999999998" ixy="0" ixz="0" iyy="2.5099999999999998" iyz="0" izz="0.0060000000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.63500000000000001" rpy="0 0 0"/>
      <geometry><cylinder radius="0.040000000000000008" length="1.27"/></geometry>
    </visual>
  </link>
</robot>
