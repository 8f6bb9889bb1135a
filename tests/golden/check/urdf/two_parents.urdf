<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="upper"/>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/> <child link="upper"/>
    <limit lower="-1" upper="1" velocity="1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/> <child link="tool"/>
    <limit lower="-1" upper="1" velocity="1"/>
  </joint>
  <joint name="shortcut" type="fixed">
    <parent link="base"/> <child link="tool"/>
  </joint>
</robot>
