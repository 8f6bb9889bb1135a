<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="tool"/>
  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.1"/>
    <parent link="base"/> <child link="tool"/>
    <origin xyz="0 0 0.2"/>
    <limit lower="-1" upper="1" velocity="1"/>
  </joint>
</robot>
