<?xml version="1.0"?>
<!-- Franka Emika Panda, 7 DoF, the arm from its base (link 0) to the flange; no hand
     (issue 19, design commit 10; docs/design/general-robots.md section 10 risk 6,
     docs/design/robot-parameters.md section 3). Every number is copied from
     docs/design/robot-parameters.md; the comment next to it names the table there and
     the original source by a tag:
       [FE-DH]  robot-parameters.md section 2.1 first table (Craig's modified DH):
                frankaemika/docs, source/control_parameters.rst, commit
                1da6bd33e741fbbffafa96e07c6c5cd4b0921055 (same table at
                03982aaf7c41af63b182b987716d5d5b5c032b98)
       [FE-XACRO] robot-parameters.md section 2.1 second table (the same joint origins
                as URDF xyz/rpy): frankaemika/franka_ros,
                franka_description/robots/common/franka_arm.xacro, commit
                b2a62ff6052db4deff8b5ad734658deea2403390
       [FE-LIM] robot-parameters.md section 2.2 table: frankaemika/docs,
                source/control-parameters-joint-panda.csv, commit
                1da6bd33e741fbbffafa96e07c6c5cd4b0921055
       [GAZ]    robot-parameters.md section 2.3 table: C. Gaz, M. Cognetti, A. Oliva,
                P. Robuffo Giordano, A. De Luca, RA-L 2019 (identified, feasible
                parameters), as written in the authors' repository
                marcocognetti/FrankaEmikaPandaDynModel,
                matlab/ConvertDynPars2VREP/DynPars2VREP.m, commit
                24d85ce4e648e2e894c832bfeee9b16711eb1a1a ("tables VIII and IX of the
                Supplementary material")
     Layout (robot-parameters.md section 3): Craig's modified DH, ^{i-1}T_i =
     Rx(alpha) Tx(a) Rz(theta_i) Tz(d) with the a, d, alpha of row i of [FE-DH]. Joint i
     has origin Rx(alpha) Tx(a) Tz(d) = xyz (a, -d sin alpha, d cos alpha), rpy
     (alpha, 0, 0) and turns about its z axis, so link "panda_link<i>" has the Craig
     frame i, which is franka_description's link frame ([FE-XACRO]). "flange" is the
     flange row of [FE-DH], a fixed joint Tz(0.107) (franka_description's panda_link8);
     a tool offset goes on top of it.
     Inertials: [GAZ] verbatim, CoM in link frame i, barycentric tensor in the axes of
     link frame i (inertial rpy 0). Link 1's CoM z is 0 as in [GAZ] (franka_ros's
     inertial.yaml has -0.04762; a shift along the fixed joint-1 axis changes neither
     M, C nor G). The base (panda_link0) does not move and carries no inertial here.
     The hand is not part of the identification and is left out.
     pi/2 is written 1.5707963267948966. Not in this file: acceleration, jerk and
     torque-rate limits of [FE-LIM] (URDF has no field for them), the friction model
     of robot-parameters.md section 2.3 (the plant has no joint friction), joint
     damping, motor inertias. No visual or collision geometry. Gravity and the tool
     offset are not in a URDF (a scenario's robot.* fields). -->
<robot name="panda">
  <link name="panda_link0"/>

  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <!-- a = 0, d = 0.333 m, alpha = 0: [FE-DH] row 1; xyz 0 0 0.333, rpy 0 0 0 as [FE-XACRO] joint 1 -->
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- q_min -2.8973, q_max 2.8973 rad, qdot_max 2.1750 rad/s, tau_max 87 N m: [FE-LIM] column J1 -->
    <limit lower="-2.8973" upper="2.8973" velocity="2.1750" effort="87"/>
  </joint>
  <link name="panda_link1">
    <inertial>
      <!-- CoM 3.875e-03, 2.081e-03, 0 m: [GAZ] row 1 -->
      <origin xyz="3.875e-03 2.081e-03 0" rpy="0 0 0"/>
      <!-- mass 4.970684 kg: [GAZ] row 1 -->
      <mass value="4.970684"/>
      <!-- Ixx, Ixy, Ixz, Iyy, Iyz, Izz [kg m^2]: [GAZ] row 1 -->
      <inertia ixx="7.0337e-01" ixy="-1.3900e-04" ixz="6.7720e-03" iyy="7.0661e-01" iyz="1.9169e-02" izz="9.1170e-03"/>
    </inertial>
  </link>

  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <!-- a = 0, d = 0, alpha = -pi/2: [FE-DH] row 2; xyz 0 0 0, rpy -pi/2 0 0 as [FE-XACRO] joint 2 -->
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- q_min -1.7628, q_max 1.7628 rad, qdot_max 2.1750 rad/s, tau_max 87 N m: [FE-LIM] column J2 -->
    <limit lower="-1.7628" upper="1.7628" velocity="2.1750" effort="87"/>
  </joint>
  <link name="panda_link2">
    <inertial>
      <!-- CoM -3.141e-03, -2.872e-02, 3.495e-03 m: [GAZ] row 2 -->
      <origin xyz="-3.141e-03 -2.872e-02 3.495e-03" rpy="0 0 0"/>
      <!-- mass 0.646926 kg: [GAZ] row 2 -->
      <mass value="0.646926"/>
      <!-- Ixx, Ixy, Ixz, Iyy, Iyz, Izz [kg m^2]: [GAZ] row 2 -->
      <inertia ixx="7.9620e-03" ixy="-3.9250e-03" ixz="1.0254e-02" iyy="2.8110e-02" iyz="7.0400e-04" izz="2.5995e-02"/>
    </inertial>
  </link>

  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <!-- a = 0, d = 0.316 m, alpha = pi/2: [FE-DH] row 3; xyz 0 -0.316 0, rpy pi/2 0 0 as [FE-XACRO] joint 3 -->
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- q_min -2.8973, q_max 2.8973 rad, qdot_max 2.1750 rad/s, tau_max 87 N m: [FE-LIM] column J3 -->
    <limit lower="-2.8973" upper="2.8973" velocity="2.1750" effort="87"/>
  </joint>
  <link name="panda_link3">
    <inertial>
      <!-- CoM 2.7518e-02, 3.9252e-02, -6.6502e-02 m: [GAZ] row 3 -->
      <origin xyz="2.7518e-02 3.9252e-02 -6.6502e-02" rpy="0 0 0"/>
      <!-- mass 3.228604 kg: [GAZ] row 3 -->
      <mass value="3.228604"/>
      <!-- Ixx, Ixy, Ixz, Iyy, Iyz, Izz [kg m^2]: [GAZ] row 3 -->
      <inertia ixx="3.7242e-02" ixy="-4.7610e-03" ixz="-1.1396e-02" iyy="3.6155e-02" iyz="-1.2805e-02" izz="1.0830e-02"/>
    </inertial>
  </link>

  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <!-- a = 0.0825 m, d = 0, alpha = pi/2: [FE-DH] row 4; xyz 0.0825 0 0, rpy pi/2 0 0 as [FE-XACRO] joint 4 -->
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- q_min -3.0718, q_max -0.0698 rad, qdot_max 2.1750 rad/s, tau_max 87 N m: [FE-LIM] column J4 -->
    <limit lower="-3.0718" upper="-0.0698" velocity="2.1750" effort="87"/>
  </joint>
  <link name="panda_link4">
    <inertial>
      <!-- CoM -5.317e-02, 1.04419e-01, 2.7454e-02 m: [GAZ] row 4 -->
      <origin xyz="-5.317e-02 1.04419e-01 2.7454e-02" rpy="0 0 0"/>
      <!-- mass 3.587895 kg: [GAZ] row 4 -->
      <mass value="3.587895"/>
      <!-- Ixx, Ixy, Ixz, Iyy, Iyz, Izz [kg m^2]: [GAZ] row 4 -->
      <inertia ixx="2.5853e-02" ixy="7.7960e-03" ixz="-1.3320e-03" iyy="1.9552e-02" iyz="8.6410e-03" izz="2.8323e-02"/>
    </inertial>
  </link>

  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <!-- a = -0.0825 m, d = 0.384 m, alpha = -pi/2: [FE-DH] row 5; xyz -0.0825 0.384 0, rpy -pi/2 0 0 as [FE-XACRO] joint 5 -->
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- q_min -2.8973, q_max 2.8973 rad, qdot_max 2.6100 rad/s, tau_max 12 N m: [FE-LIM] column J5 -->
    <limit lower="-2.8973" upper="2.8973" velocity="2.6100" effort="12"/>
  </joint>
  <link name="panda_link5">
    <inertial>
      <!-- CoM -1.1953e-02, 4.1065e-02, -3.8437e-02 m: [GAZ] row 5 -->
      <origin xyz="-1.1953e-02 4.1065e-02 -3.8437e-02" rpy="0 0 0"/>
      <!-- mass 1.225946 kg: [GAZ] row 5 -->
      <mass value="1.225946"/>
      <!-- Ixx, Ixy, Ixz, Iyy, Iyz, Izz [kg m^2]: [GAZ] row 5 -->
      <inertia ixx="3.5549e-02" ixy="-2.1170e-03" ixz="-4.0370e-03" iyy="2.9474e-02" iyz="2.2900e-04" izz="8.6270e-03"/>
    </inertial>
  </link>

  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <!-- a = 0, d = 0, alpha = pi/2: [FE-DH] row 6; xyz 0 0 0, rpy pi/2 0 0 as [FE-XACRO] joint 6 -->
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- q_min -0.0175, q_max 3.7525 rad, qdot_max 2.6100 rad/s, tau_max 12 N m: [FE-LIM] column J6 -->
    <limit lower="-0.0175" upper="3.7525" velocity="2.6100" effort="12"/>
  </joint>
  <link name="panda_link6">
    <inertial>
      <!-- CoM 6.0149e-02, -1.4117e-02, -1.0517e-02 m: [GAZ] row 6 -->
      <origin xyz="6.0149e-02 -1.4117e-02 -1.0517e-02" rpy="0 0 0"/>
      <!-- mass 1.666555 kg: [GAZ] row 6 -->
      <mass value="1.666555"/>
      <!-- Ixx, Ixy, Ixz, Iyy, Iyz, Izz [kg m^2]: [GAZ] row 6 -->
      <inertia ixx="1.9640e-03" ixy="1.0900e-04" ixz="-1.1580e-03" iyy="4.3540e-03" iyz="3.4100e-04" izz="5.4330e-03"/>
    </inertial>
  </link>

  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <!-- a = 0.088 m, d = 0, alpha = pi/2: [FE-DH] row 7; xyz 0.088 0 0, rpy pi/2 0 0 as [FE-XACRO] joint 7 -->
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- q_min -2.8973, q_max 2.8973 rad, qdot_max 2.6100 rad/s, tau_max 12 N m: [FE-LIM] column J7 -->
    <limit lower="-2.8973" upper="2.8973" velocity="2.6100" effort="12"/>
  </joint>
  <link name="panda_link7">
    <inertial>
      <!-- CoM 1.0517e-02, -4.252e-03, 6.1597e-02 m: [GAZ] row 7 -->
      <origin xyz="1.0517e-02 -4.252e-03 6.1597e-02" rpy="0 0 0"/>
      <!-- mass 7.35522e-01 kg: [GAZ] row 7 -->
      <mass value="7.35522e-01"/>
      <!-- Ixx, Ixy, Ixz, Iyy, Iyz, Izz [kg m^2]: [GAZ] row 7 -->
      <inertia ixx="1.2516e-02" ixy="-4.2800e-04" ixz="-1.1960e-03" iyy="1.0027e-02" iyz="-7.4100e-04" izz="4.8150e-03"/>
    </inertial>
  </link>

  <!-- The flange -->
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="flange"/>
    <!-- a = 0, d = 0.107 m, alpha = 0, theta = 0: [FE-DH] row flange; xyz 0 0 0.107 as [FE-XACRO] joint 8 (fixed) -->
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <link name="flange"/>
</robot>
