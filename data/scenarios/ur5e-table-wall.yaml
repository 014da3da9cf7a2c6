# The paper's task in 3-D on a Universal Robots UR5e (data/robots/ur5e.urdf,
# numbers from UR's published DH and inertial parameters): the tool point
# (0.1 m beyond the flange, tool pointing down) slides along a table (z = 0)
# towards a wall (x = -0.6; the UR5e reaches along -x), hits the wall edge
# (a plastic impact removes the normal velocity), slides up the wall to
# z = 0.25, back down to the edge, and back along the table to the start;
# the path repeats. Legs of 0.25 m at the paper's 0.24 m/s, so one cycle is
# 4.17 s, as in the paper. The tool orientation is held fixed (6 joints:
# position + orientation, no redundancy). Every field: docs/scenario.md, docs/robots.md.
name: ur5e-table-wall
robot:
  urdf: ../robots/ur5e.urdf
  base_link: base
  tip_link: flange
  tool_offset_m: [0.0, 0.0, 0.1]
  gravity_vector_m_per_s2: [0.0, 0.0, -9.81]
environment:
  faces:
    - {normal: [0, 0, 1], offset_m: 0.0}    # the table, z = 0
    - {normal: [1, 0, 0], offset_m: -0.6}   # the wall, x = -0.6
  restitution: 0.0
  baumgarte_rate_per_s: 50
reference:
  kind: paper
  waypoints_m: [[-0.35, -0.15, 0.0], [-0.6, -0.15, 0.0], [-0.6, -0.15, 0.25], [-0.6, -0.15, 0.0], [-0.35, -0.15, 0.0]]
  speed_m_per_s: 0.24
  # elbow up, wrist down: the UR "home" posture; picks the IK branch
  q_seed_rad: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
# Gains: the paper's gamma, epsilon, eta and MB, with kd = 0.2 instead of 30.
# With kd = 30 the sampled loop is unstable: the wrist's smallest inertia
# (lambda_min(M) = 2.5e-4 kg m^2; rotor inertias are not published, so not
# modelled) gives kd T_s / lambda_min = 120 >> 2, and the run fails within
# 5 ms (kd = 1 fails at 18 ms). kd = 0.2 is stable but, with one scalar kd
# for joints whose inertias differ by 2e4, the heavy joints' s decays at
# kd / M ~ 0.04 1/s: the tracking is poor (docs/robots.md, "Findings").
controller:
  type: robust_adaptive
  gamma: 10
  epsilon: 0.01
  kd: 0.2
  eta: 1
  mb: 0.2
sensors:
  encoder_bits: 0
  velocity: ideal
simulation:
  integrator: accurate
  control_rate_hz: 1000
  duration_s: 8.3333
