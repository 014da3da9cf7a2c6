<?xml version="1.0"?>
<!-- The paper's 2-link arm (SPEC section 1; core/arm.hpp) as a URDF
     (docs/design/general-robots.md section 7): links of 1 m, 1 kg point
     masses at the link tips, the arm in the x-y plane.
     Conventions of the paper kept exactly:
     - zero configuration along +y: link 1 runs from the base to (0, 1, 0),
       where joint 2 sits;
     - axes 0 0 -1: a positive angle turns +y towards +x, as x = l sin q,
       y = l cos q;
     - inertia tensors zero: point masses. A sphere of radius r would add
       (2/5) m r^2 to M (4e-7 at r = 1 mm), far above the 1e-12 agreement.
     Not in a URDF, so given next to it (a scenario's robot.* fields):
     tool offset (0, 1, 0) in link2 (the tip, at the second mass), gravity
     (0, -9.8, 0), and absolute joint coordinates (the paper's angles are
     measured from +y, not from the previous link; KdlChain maps them). -->
<robot name="paper_2link">
  <link name="base"/>

  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
  </joint>

  <link name="link1">
    <inertial>
      <!-- point mass at the tip of link 1 -->
      <origin xyz="0 1 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 1 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
  </joint>

  <link name="link2">
    <inertial>
      <!-- point mass at the tip of link 2 -->
      <origin xyz="0 1 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
