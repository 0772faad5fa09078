<?xml version="1.0"?>
<!-- The open tree of the paper's 2-RRR (sdrectl.plants.rrr2, RRR2_DEFAULTS), cut at S,
     written for sdrectl's tests: planar in x-y, joints about z; set gravity along -y.
     The loop closes where the point S (a5 along link5, a4 along link4) coincides. -->
<robot name="rrr2">
  <link name="base"/>
  <joint name="theta1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0.0 0.0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <link name="link1"><inertial><origin xyz="0.25 0.0 0"/><mass value="3.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0625"/></inertial></link>
  <joint name="motor3" type="fixed"><parent link="link1"/><child link="stator3"/><origin xyz="0.5 0.0 0"/><axis xyz="0 0 1"/></joint>
  <link name="stator3"><inertial><origin xyz="0.0 0.0 0"/><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0"/></inertial></link>
  <joint name="theta3" type="revolute"><parent link="link1"/><child link="link3"/><origin xyz="0.5 0.0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <link name="link3"><inertial><origin xyz="0.25 0.0 0"/><mass value="3.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0625"/></inertial></link>
  <joint name="theta5" type="revolute"><parent link="link3"/><child link="link5"/><origin xyz="0.5 0.0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <link name="link5"><inertial><origin xyz="0.2481365379103305 0.03046733585128687 0"/><mass value="4.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.08333333333333333"/></inertial></link>
  <joint name="theta2" type="revolute"><parent link="base"/><child link="link2"/><origin xyz="0.8 0.0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <link name="link2"><inertial><origin xyz="0.25 0.0 0"/><mass value="3.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0625"/></inertial></link>
  <joint name="theta4" type="revolute"><parent link="link2"/><child link="link4"/><origin xyz="0.5 0.0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <link name="link4"><inertial><origin xyz="0.25 0.0 0"/><mass value="3.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0625"/></inertial></link>
</robot>
