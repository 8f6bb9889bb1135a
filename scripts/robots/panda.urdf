<?xml version="1.0"?>
<!-- A 7-DOF Franka Emika Panda, written from its published kinematic parameters: the
     modified (Craig) Denavit-Hartenberg table, joint limits and velocity limits of the Franka
     Control Interface documentation ("Robot and interface specifications",
     frankaemika.github.io/docs/control_parameters.html). Row i of the table gives
     RotX(alpha) TransX(a) RotZ(theta) TransZ(d); as a URDF origin that is
     xyz = (a, -d sin(alpha), d cos(alpha)), rpy = (alpha, 0, 0), the joint about z.
     Collision shapes: one capsule or sphere per link, a coarse envelope of the real links
     (radii from the datasheet's drawings, rounded up). -->
<robot name="panda">
  <link name="panda_link0">
    <collision><origin xyz="-0.04 0 0.05"/><geometry><cylinder radius="0.11" length="0.1"/></geometry></collision>
  </link>
  <link name="panda_link1">
    <collision><origin xyz="0 0 -0.19"/><geometry><capsule radius="0.08" length="0.2"/></geometry></collision>
  </link>
  <link name="panda_link2">
    <collision><origin xyz="0 -0.08 0" rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.08" length="0.16"/></geometry></collision>
  </link>
  <link name="panda_link3">
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.07" length="0.16"/></geometry></collision>
  </link>
  <link name="panda_link4">
    <collision><origin xyz="-0.04 0.04 0"/><geometry><sphere radius="0.09"/></geometry></collision>
  </link>
  <link name="panda_link5">
    <collision><origin xyz="0 0.04 -0.15"/><geometry><capsule radius="0.07" length="0.22"/></geometry></collision>
  </link>
  <link name="panda_link6">
    <collision><origin xyz="0.04 0 0"/><geometry><sphere radius="0.08"/></geometry></collision>
  </link>
  <link name="panda_link7">
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.06" length="0.1"/></geometry></collision>
  </link>
  <link name="panda_link8"/>
  <joint name="panda_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <parent link="panda_link0"/> <child link="panda_link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.1750" effort="87"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="panda_link1"/> <child link="panda_link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.1750" effort="87"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <parent link="panda_link2"/> <child link="panda_link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.1750" effort="87"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="panda_link3"/> <child link="panda_link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.1750" effort="87"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="panda_link4"/> <child link="panda_link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.6100" effort="12"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="panda_link5"/> <child link="panda_link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.6100" effort="12"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="panda_link6"/> <child link="panda_link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.6100" effort="12"/>
  </joint>
  <joint name="panda_joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
    <parent link="panda_link7"/> <child link="panda_link8"/>
  </joint>
</robot>
