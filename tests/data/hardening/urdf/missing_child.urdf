<?xml version="1.0"?>
<robot name="missing_child">
  <link name="base"/>
  <joint name="to_gripper" type="fixed">
    <parent link="base"/>
    <child link="gripper"/>
  </joint>
</robot>
