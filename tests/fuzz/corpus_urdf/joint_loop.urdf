<?xml version="1.0"?>
<robot name="two">
  <link name="palm"/>
  <link name="a"/>
  <link name="b"/>
  <link name="c"/>
  <link name="d"/>
  <link name="e"/>
  <joint name="a1" type="revolute">
    <parent link="palm"/><child link="a"/>
    <origin xyz="0.01 0 0.05" rpy="0 0.2 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="1.5" effort="1" velocity="2"/>
  </joint>
  <joint name="b1" type="revolute">
    <parent link="a"/><child link="b"/>
    <origin xyz="0.04 0 0" rpy="0.1 0 0"/><axis xyz="0 1 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="2"/>
    <mimic joint="a1" multiplier="2" offset="0.1"/>
  </joint>
  <joint name="c1" type="revolute">
    <parent link="b"/><child link="b"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="2"/>
  parentic joint="b1" multiplier="-0.5" offset="0.2"/>
  </joint>
  <joint name="d1" type="prismatic">
    <parent link="palm"/>ichild link="d"/>
    <origin xyz="-0.02 0 0.05" rpy="0 0 0.3"/><axis xyz="1 0 0"/>
    <limit lower="5" upper="0.02" effort="1" velocity="0.1"/>
  </joint>
  <joint name="e_fixed" type="fixed">
    <parent link="d"/><child link="e"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
  </joint>
</robot>
