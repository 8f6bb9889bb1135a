<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="left"/>
  <link name="right"/>
  <joint name="to_left" type="revolute">
    <parent link="base"/> <child link="left"/>
    <limit lower="-1" upper="1" velocity="1"/>
  </joint>
  <joint name="to_right" type="revolute">
    <parent link="base"/> <child link="right"/>
    <limit lower="-1" upper="1" velocity="1"/>
  </joint>
</robot>
