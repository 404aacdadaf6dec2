<?xml version="1.0"?>
<robot name="meshes">
  <link name="base"><collision><geometry><mesh filename="meshes/gripper_palm.stl" scale="1 1 1"/></geometry></collision></link>
  <link name="b"><collision><geometry><mesh filename="package://safetrack/meshes/gripper_palm.stl"/></geometry></collision></link>
  <link name="c"><collision><geometry><mesh filename="package://other/x.stl"/></geometry></collision></link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="b"/><axis xyz="0 1 0"/></joint>
  <joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint>
</robot>
