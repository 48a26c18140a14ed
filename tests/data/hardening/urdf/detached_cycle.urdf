<?xml version="1.0"?>
<robot name="detached_cycle">
  <link name="base"/>
  <link name="arm"/>
  <link name="ring_a"/>
  <link name="ring_b"/>
  <joint name="base_arm" type="fixed"><parent link="base"/><child link="arm"/></joint>
  <joint name="ring_ab" type="fixed"><parent link="ring_a"/><child link="ring_b"/></joint>
  <joint name="ring_ba" type="fixed"><parent link="ring_b"/><child link="ring_a"/></joint>
</robot>
