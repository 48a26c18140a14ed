<?xml version="1.0"?>
<!-- A link box of negative size: once accepted as geometry. -->
<robot name="negative_box">
  <link name="base"><collision><geometry><box size="0.2 -0.2 0.2"/></geometry></collision></link>
</robot>
