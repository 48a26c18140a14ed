<?xml version="1.0"?>
<robot name="two_parents">
  <link name="base"/>
  <link name="left"/>
  <link name="hand"/>
  <joint name="to_left" type="fixed"><parent link="base"/><child link="left"/></joint>
  <joint name="to_hand" type="fixed"><parent link="base"/><child link="hand"/></joint>
  <joint name="left_to_hand" type="fixed"><parent link="left"/><child link="hand"/></joint>
</robot>
