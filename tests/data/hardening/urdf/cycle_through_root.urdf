<?xml version="1.0"?>
<robot name="cycle_through_root">
  <link name="base"/>
  <link name="upper"/>
  <link name="hand"/>
  <joint name="shoulder" type="fixed"><parent link="base"/><child link="upper"/></joint>
  <joint name="wrist" type="fixed"><parent link="upper"/><child link="hand"/></joint>
  <joint name="back_to_base" type="fixed"><parent link="hand"/><child link="base"/></joint>
</robot>
