<?xml version="1.0"?>
<!-- std/gantry.urdf — the six-DOF gantry of std/gantry.task (Afma6 numbers) as a URDF, run by
     the same path as any arm. Three prismatic joints x, y, z, then the turret q4 about z, the
     wrist q5 (the wrist offset L = -0.06924 m along the turret's x) and q6 about the flange z.
     The hand-written gantry couples q5 into q6 (fRe = ... Rz(q6 - c56 q5 + pi)); a URDF joint
     moves by its own velocity, so the URDF's q6 is the flange angle q6 - c56 q5 (the reference
     test maps one onto the other). -->
<robot name="gantry">
  <link name="base"/>
  <link name="carriage_x"/>
  <link name="carriage_y"/>
  <link name="carriage_z"/>
  <link name="turret"/>
  <link name="wrist"/>
  <link name="flange"/>
  <joint name="q1" type="prismatic">
    <parent link="base"/> <child link="carriage_x"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.7501" upper="0.6001" velocity="0.2" effort="0"/>
  </joint>
  <joint name="q2" type="prismatic">
    <parent link="carriage_x"/> <child link="carriage_y"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.6501" upper="0.6701" velocity="0.2" effort="0"/>
  </joint>
  <joint name="q3" type="prismatic">
    <parent link="carriage_y"/> <child link="carriage_z"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5001" upper="0.4601" velocity="0.2" effort="0"/>
  </joint>
  <joint name="q4" type="revolute">
    <parent link="carriage_z"/> <child link="turret"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.7301" upper="2.7301" velocity="0.7" effort="0"/>
  </joint>
  <joint name="q5" type="revolute">
    <parent link="turret"/> <child link="wrist"/>
    <!-- Rz(pi/2) Ry(pi/2), then Ry(-q5): Ry(pi/2 - q5) -->
    <origin xyz="-0.06924 0 0" rpy="0 1.5707963267948966 1.5707963267948966"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3001" upper="2.4801" velocity="0.7" effort="0"/>
  </joint>
  <joint name="q6" type="revolute">
    <parent link="wrist"/> <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5901" upper="1.5901" velocity="0.7" effort="0"/>
  </joint>
</robot>
