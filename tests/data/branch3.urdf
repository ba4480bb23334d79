<?xml version="1.0"?>
<!-- 3-joint test chain: revolute, continuous, prismatic (negative axis), a fixed joint
     in the middle of the chain, a branch hanging off the chain, a fixed tool frame, a link fixed to the base. -->
<robot name="branch3">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="3.0"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.1 0.02 0.15" rpy="0.1 0.2 0.3"/><mass value="1.5"/>
      <inertia ixx="0.011" iyy="0.012" izz="0.008" ixy="0.001" ixz="-0.0005" iyz="0.0002"/></inertial>
  </link>
  <link name="link1b">
    <inertial><origin xyz="0.0 0.0 0.05"/><mass value="0.4"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.0015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.25 0 0.01" rpy="0 0.3 0"/><mass value="1.2"/>
      <inertia ixx="0.004" iyy="0.02" izz="0.021" ixy="0" ixz="0.0001" iyz="0"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="-0.05 0.01 0.02"/><mass value="0.6"/>
      <inertia ixx="0.002" iyy="0.003" izz="0.0025" ixy="0.0001" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tool0"/>
  <link name="mount"/>
  <link name="branch_link">
    <inertial><origin xyz="0 0.1 0"/><mass value="0.8"/>
      <inertia ixx="0.003" iyy="0.001" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.2" rpy="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <joint name="mid_fixed" type="fixed">
    <parent link="link1"/><child link="link1b"/>
    <origin xyz="0.05 0 0.3" rpy="0.2 -0.1 0.4"/>
  </joint>
  <joint name="j2" type="continuous">
    <parent link="link1b"/><child link="link2"/>
    <origin xyz="0 0.02 0.1" rpy="1.5707963267948966 0 0"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="branch_joint" type="revolute">
    <parent link="link1b"/><child link="branch_link"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="5"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0.5 0"/><axis xyz="-1 0 0"/>
    <limit lower="-0.2" upper="0.2" effort="10" velocity="1"/>
  </joint>
  <joint name="mount_fixed" type="fixed">
    <parent link="base_link"/><child link="mount"/>
    <origin xyz="0.1 -0.05 0.02" rpy="0.3 0 -0.2"/>
  </joint>
  <joint name="tool_fixed" type="fixed">
    <parent link="link3"/><child link="tool0"/>
    <origin xyz="0.1 0 0"/>
  </joint>
</robot>
