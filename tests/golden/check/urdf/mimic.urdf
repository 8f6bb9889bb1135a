<?xml version="1.0"?>
<robot name="gripper">
  <link name="base"/>
  <link name="finger1"/>
  <link name="finger2"/>
  <joint name="f1" type="prismatic">
    <parent link="base"/> <child link="finger1"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1"/>
  </joint>
  <joint name="f2" type="prismatic">
    <parent link="finger1"/> <child link="finger2"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1"/>
    <mimic joint="f1"/>
  </joint>
</robot>
