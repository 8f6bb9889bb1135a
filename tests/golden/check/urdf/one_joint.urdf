<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="tool"/>
  <joint name="j1" type="revolute">
    <parent link="base"/> <child link="tool"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1"/>
  </joint>
</robot>
