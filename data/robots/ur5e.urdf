<?xml version="1.0"?>
<!-- Universal Robots UR5e, 6 DoF, base to tool flange (issue 19, design commit 9;
     docs/design/general-robots.md section 10 risk 6, docs/design/robot-parameters.md
     section 3). Every number is copied from docs/design/robot-parameters.md; the
     comment next to it names the table there and the original source by a tag:
       [UR-DH]  robot-parameters.md section 1.1 table: Universal Robots, "DH Parameters
                for calculations of kinematics and dynamics",
                https://www.universal-robots.com/articles/ur/application-installation/dh-parameters-for-calculations-of-kinematics-and-dynamics/
                (earlier FAQ 45257, https://www.universal-robots.com/how-tos-and-faqs/faq/ur-faq/parameters-for-calculations-of-kinematics-and-dynamics-45257/)
       [UR-ROS-I] robot-parameters.md section 1.2 "Inertial data" table:
                UniversalRobots/Universal_Robots_ROS2_Description,
                config/ur5e/physical_parameters.yaml, commit
                3426d67483649aae5515acadce69bfe471f2c935 (identical in
                ros-industrial/universal_robot ur_description/config/ur5e/physical_parameters.yaml
                at 82632f5e0198db9b5bcde70a12fed923b20030c6)
       [UR-LIM] robot-parameters.md section 1.3 table:
                UniversalRobots/Universal_Robots_ROS2_Description,
                config/ur5e/joint_limits.yaml, commit 2221ec0f720fb1af99339eb891639b499b62f1da
     Layout (robot-parameters.md section 3): standard DH, ^{i-1}T_i = Rz(theta_i)
     Tz(d_i) Tx(a_i) Rx(alpha_i). Joint i is a revolute joint about z with identity
     origin (link "theta<i>" is DH frame i-1 turned by theta_i), followed by a fixed
     joint "dh<i>" with origin Tz(d_i) Tx(a_i) Rx(alpha_i) = xyz (a_i, 0, d_i),
     rpy (alpha_i, 0, 0) into link "link<i>", whose frame is DH frame i. "base" is
     DH frame 0 (the robot's base frame as UR's DH table has it: at q = 0 the arm
     reaches along -x). "flange" is DH frame 6, the tool flange (a fixed joint with
     identity origin, so that the tip link has the same name as in panda.urdf).
     Inertials: mass and centre of mass of link i are UR's [UR-DH], given in DH frame i,
     copied verbatim. UR's page has no inertia tensors ("the inertia matrix values for
     UR3e and UR5e are negligible"): the tensors are those of the ROS description
     [UR-ROS-I], about the CoM in the ROS inertial frame. Moving them into DH frame i is
     I_DH = R I R' with R the orientation of that ROS inertial frame in DH frame i; for
     every link of the UR5e R is the identity: the ROS inertial rpy (shoulder and
     wrist_1 (pi/2, 0, 0), wrist_2 (-pi/2, 0, 0), the others 0) is exactly the rotation
     from the ROS link frame to DH frame i (DH1 = shoulder_link Rx(pi/2), DH2 =
     upper_arm_link Tx(-0.425), DH3 = forearm_link Tx(-0.3922), DH4 = wrist_1_link
     Rx(pi/2), DH5 = wrist_2_link Rx(-pi/2), DH6 = wrist_3_link; the CoMs of [UR-DH]
     and [UR-ROS-I] agree through the same relations). So the tensors are copied
     verbatim with inertial rpy 0. tests/test_real_arms.cpp checks this: M of this file
     equals M of the chain written in the ROS frames with the ROS CoMs and inertial rpy,
     to 1e-12.
     Position limits are in degrees in [UR-LIM]; here in rad: 360 deg = 2 pi =
     6.283185307179586, 180 deg = pi = 3.141592653589793; velocity 180 deg/s = pi rad/s.
     Not in this file, because no source publishes them: acceleration limits ("not
     publicly available", [UR-LIM]), motor (rotor) inertias, joint friction. No visual
     or collision geometry. Gravity and the tool offset are not in a URDF (a
     scenario's robot.* fields). -->
<robot name="ur5e">
  <link name="base"/>

  <!-- Joint 1 -->
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base"/>
    <child link="theta1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- lower/upper -360/360 deg, velocity 180 deg/s, effort 150.0 N m: [UR-LIM] row shoulder_pan -->
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150.0"/>
  </joint>
  <link name="theta1"/>
  <joint name="dh1" type="fixed">
    <parent link="theta1"/>
    <child link="link1"/>
    <!-- a1 = 0, d1 = 0.1625 m, alpha1 = pi/2: [UR-DH] row 1 -->
    <origin xyz="0 0 0.1625" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="link1">
    <inertial>
      <!-- centre of mass [0, -0.02561, 0.00193] m in DH frame 1: [UR-DH] row 1 -->
      <origin xyz="0 -0.02561 0.00193" rpy="0 0 0"/>
      <!-- mass 3.761 kg: [UR-DH] row 1 (the same in [UR-ROS-I] row shoulder) -->
      <mass value="3.761"/>
      <!-- [UR-ROS-I] row shoulder, verbatim (R = identity, see the header) -->
      <inertia ixx="0.00700210" ixy="0.00000073" ixz="-0.00001053" iyy="0.00648091" iyz="0.00049994" izz="0.00657286"/>
    </inertial>
  </link>

  <!-- Joint 2 -->
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="link1"/>
    <child link="theta2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- lower/upper -360/360 deg, velocity 180 deg/s, effort 150.0 N m: [UR-LIM] row shoulder_lift -->
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150.0"/>
  </joint>
  <link name="theta2"/>
  <joint name="dh2" type="fixed">
    <parent link="theta2"/>
    <child link="link2"/>
    <!-- a2 = -0.425 m, d2 = 0, alpha2 = 0: [UR-DH] row 2 -->
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
  </joint>
  <link name="link2">
    <inertial>
      <!-- centre of mass [0.2125, 0, 0.11336] m in DH frame 2: [UR-DH] row 2 -->
      <origin xyz="0.2125 0 0.11336" rpy="0 0 0"/>
      <!-- mass 8.058 kg: [UR-DH] row 2 (the same in [UR-ROS-I] row upper_arm) -->
      <mass value="8.058"/>
      <!-- [UR-ROS-I] row upper_arm, verbatim (R = identity, see the header) -->
      <inertia ixx="0.01505885" ixy="-0.00005400" ixz="0.00000563" iyy="0.33388086" iyz="-0.00000181" izz="0.33247207"/>
    </inertial>
  </link>

  <!-- Joint 3 -->
  <joint name="elbow_joint" type="revolute">
    <parent link="link2"/>
    <child link="theta3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- lower/upper -180/180 deg ([UR-LIM] says this is artificially half the real range),
         velocity 180 deg/s, effort 150.0 N m: [UR-LIM] row elbow -->
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.141592653589793" effort="150.0"/>
  </joint>
  <link name="theta3"/>
  <joint name="dh3" type="fixed">
    <parent link="theta3"/>
    <child link="link3"/>
    <!-- a3 = -0.3922 m, d3 = 0, alpha3 = 0: [UR-DH] row 3 -->
    <origin xyz="-0.3922 0 0" rpy="0 0 0"/>
  </joint>
  <link name="link3">
    <inertial>
      <!-- centre of mass [0.15, 0.0, 0.0265] m in DH frame 3: [UR-DH] row 3 -->
      <origin xyz="0.15 0.0 0.0265" rpy="0 0 0"/>
      <!-- mass 2.846 kg: [UR-DH] row 3 (the same in [UR-ROS-I] row forearm) -->
      <mass value="2.846"/>
      <!-- [UR-ROS-I] row forearm, verbatim (R = identity, see the header) -->
      <inertia ixx="0.00399632" ixy="-0.00001365" ixz="0.00137272" iyy="0.07879254" iyz="-0.00000660" izz="0.07848510"/>
    </inertial>
  </link>

  <!-- Joint 4 -->
  <joint name="wrist_1_joint" type="revolute">
    <parent link="link3"/>
    <child link="theta4"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- lower/upper -360/360 deg, velocity 180 deg/s, effort 28.0 N m: [UR-LIM] row wrist_1 -->
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28.0"/>
  </joint>
  <link name="theta4"/>
  <joint name="dh4" type="fixed">
    <parent link="theta4"/>
    <child link="link4"/>
    <!-- a4 = 0, d4 = 0.1333 m, alpha4 = pi/2: [UR-DH] row 4 -->
    <origin xyz="0 0 0.1333" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="link4">
    <inertial>
      <!-- centre of mass [0, -0.0018, 0.01634] m in DH frame 4: [UR-DH] row 4 -->
      <origin xyz="0 -0.0018 0.01634" rpy="0 0 0"/>
      <!-- mass 1.37 kg: [UR-DH] row 4 (the same in [UR-ROS-I] row wrist_1) -->
      <mass value="1.37"/>
      <!-- [UR-ROS-I] row wrist_1, verbatim (R = identity, see the header) -->
      <inertia ixx="0.00165491" ixy="-0.00000282" ixz="-0.00000438" iyy="0.00135962" iyz="0.00010157" izz="0.00126279"/>
    </inertial>
  </link>

  <!-- Joint 5 -->
  <joint name="wrist_2_joint" type="revolute">
    <parent link="link4"/>
    <child link="theta5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- lower/upper -360/360 deg, velocity 180 deg/s, effort 28.0 N m: [UR-LIM] row wrist_2 -->
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28.0"/>
  </joint>
  <link name="theta5"/>
  <joint name="dh5" type="fixed">
    <parent link="theta5"/>
    <child link="link5"/>
    <!-- a5 = 0, d5 = 0.0997 m, alpha5 = -pi/2: [UR-DH] row 5 -->
    <origin xyz="0 0 0.0997" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="link5">
    <inertial>
      <!-- centre of mass [0, 0.0018, 0.01634] m in DH frame 5: [UR-DH] row 5 -->
      <origin xyz="0 0.0018 0.01634" rpy="0 0 0"/>
      <!-- mass 1.3 kg: [UR-DH] row 5 (the same in [UR-ROS-I] row wrist_2) -->
      <mass value="1.3"/>
      <!-- [UR-ROS-I] row wrist_2, verbatim (R = identity, see the header) -->
      <inertia ixx="0.00135617" ixy="-0.00000274" ixz="0.00000444" iyy="0.00127827" iyz="-0.00005048" izz="0.00096614"/>
    </inertial>
  </link>

  <!-- Joint 6 -->
  <joint name="wrist_3_joint" type="revolute">
    <parent link="link5"/>
    <child link="theta6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- lower/upper -360/360 deg, velocity 180 deg/s, effort 28.0 N m: [UR-LIM] row wrist_3 -->
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28.0"/>
  </joint>
  <link name="theta6"/>
  <joint name="dh6" type="fixed">
    <parent link="theta6"/>
    <child link="link6"/>
    <!-- a6 = 0, d6 = 0.0996 m, alpha6 = 0: [UR-DH] row 6 -->
    <origin xyz="0 0 0.0996" rpy="0 0 0"/>
  </joint>
  <link name="link6">
    <inertial>
      <!-- centre of mass [0, 0, -0.001159] m in DH frame 6: [UR-DH] row 6 -->
      <origin xyz="0 0 -0.001159" rpy="0 0 0"/>
      <!-- mass 0.365 kg: [UR-DH] row 6 (the same in [UR-ROS-I] row wrist_3) -->
      <mass value="0.365"/>
      <!-- [UR-ROS-I] row wrist_3, verbatim (R = identity, see the header) -->
      <inertia ixx="0.00018694" ixy="0.00000006" ixz="-0.00000017" iyy="0.00018908" iyz="-0.00000092" izz="0.00025756"/>
    </inertial>
  </link>

  <!-- The tool flange: DH frame 6 itself (d6 of [UR-DH] reaches the flange). -->
  <joint name="flange_joint" type="fixed">
    <parent link="link6"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="flange"/>
</robot>
