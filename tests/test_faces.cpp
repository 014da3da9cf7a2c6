// The face chain (guide.cpp, docs/design/general-robots.md section 3): the
// planar builder bit for bit against the polyline guide's formulas, the
// spatial builder on the table-wall example (phi, edge guards, their signs,
// tangents), its refusals, and free motion (no face) through the dynamics and
// a passive run; the spatial code paths of the dynamics and the simulator on
// a spatial 3-joint chain (KdlChain) on the table and the wall.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/dynamics.hpp"
#include "switchtune/core/guide.hpp"
#include "switchtune/core/kdl_chain.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/core/sensors.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/core/types.hpp"
#include "switchtune/io/scenario.hpp"
#include "test_support.hpp"

namespace switchtune {
namespace {

using namespace switchtune_test;
using Eigen::Vector3d;

TEST(DynamicsTest, GuideGeometryOfDefaultL) {
  const Guide guide;
  ASSERT_EQ(guide.segment_count(), 2);
  EXPECT_EQ(guide.dim(), 2);
  // Tangent rotated by +90 deg: segment 0 (+x) -> (0, 1); segment 1 (+y) -> (-1, 0).
  EXPECT_NEAR((guide.normal(0) - Vec2(0, 1)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((guide.normal(1) - Vec2(-1, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(guide.length(0), 0.5, 1e-15);
  EXPECT_NEAR(guide.length(1), 0.8, 1e-15);
  EXPECT_NEAR(guide.phi(0, Vec2(0.3, 1.25)), 0.05, 1e-15);     // y - y_c
  EXPECT_NEAR(guide.phi(1, Vec2(0.45, 1.5)), 0.05, 1e-15);     // -(x - x_c)
  EXPECT_NEAR(guide.arc(0, Vec2(0.3, 1.25)), 0.3, 1e-15);
  EXPECT_NEAR(guide.arc(1, Vec2(0.45, 1.5)), 0.3, 1e-15);
}

// ---------------------------------------------------------------------------
// Planar builder: the polyline guide's arithmetic, bit for bit
// ---------------------------------------------------------------------------

// The polyline guide's formulas as they were (guide.cpp and dynamics.cpp
// before the face chain), written out: the face chain must give these very
// doubles, or every output of the paper's runs changes in its last bits.
struct OldSegment {
  Vec2 v, t, n;
  double len;
};
std::vector<OldSegment> old_segments(const std::vector<Vec2>& vs) {
  std::vector<OldSegment> out;
  for (std::size_t j = 0; j + 1 < vs.size(); ++j) {
    const Vec2 d = vs[j + 1] - vs[j];
    OldSegment s;
    s.v = vs[j];
    s.len = d.norm();
    s.t = d / d.norm();
    s.n = Vec2(-s.t.y(), s.t.x());
    out.push_back(s);
  }
  return out;
}

TEST(FaceChainTest, PlanarBuilderGivesThePolylineGuidesPhiArcAndGuardsBitForBit) {
  std::mt19937_64 rng(property_seed());
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<std::vector<Vec2>> polylines = {
      GuideParameters{}.vertices_m,                                   // the paper's L
      {Vec2(0, 1.2), Vec2(0.5, 1.2), Vec2(0.8, 1.5)},                  // test_simulator's obtuse corner
      {Vec2(0, 1.2), Vec2(0.5, 1.2), Vec2(0.4, 0.6)},                  // and its acute one
  };
  for (int i = 0; i < 5; ++i) {  // random polylines of 2 to 5 segments
    std::vector<Vec2> vs;
    const int nv = 3 + i % 4;
    for (int j = 0; j < nv; ++j) vs.push_back(Vec2(u(rng), u(rng)));
    polylines.push_back(vs);
  }
  const PlanarArm arm;
  const RobotModel robot(arm);
  const Vec dq = V2(0.3, -0.2), tau = V2(0.0, 0.0);
  for (std::size_t c = 0; c < polylines.size(); ++c) {
    SCOPED_TRACE("polyline " + std::to_string(c));
    GuideParameters gp;
    gp.vertices_m = polylines[c];
    const FaceChain fc(gp);
    const std::vector<OldSegment> old = old_segments(gp.vertices_m);
    ASSERT_EQ(fc.face_count(), static_cast<int>(old.size()));
    const int m = fc.face_count();
    for (int k = 0; k < m; ++k) {
      const Face<2>& f = fc.face<2>(k);
      EXPECT_EQ(f.normal, old[k].n);
      EXPECT_EQ(f.tangent, old[k].t);
      EXPECT_EQ(f.entry_tangent, old[k].t);
      EXPECT_EQ(fc.length(k), old[k].len);
      EXPECT_EQ(f.has_forward, k + 1 < m);
      EXPECT_EQ(f.has_backward, k > 0);
      for (int s = 0; s < 50; ++s) {
        const Vec2 p(u(rng), u(rng));
        const double phi = old[k].n.dot(p - old[k].v);   // Guide::phi
        const double arc = old[k].t.dot(p - old[k].v);   // Guide::arc
        EXPECT_EQ(f.phi(p), phi);
        EXPECT_EQ(fc.phi(k, p), phi);
        EXPECT_EQ(fc.row_phi(Mode{k, false}, 0, p), phi);
        EXPECT_EQ(fc.arc(k, p), arc);
        EXPECT_EQ(f.forward_guard(p), old[k].len - arc);  // guards: g0 = L_k - arc
        EXPECT_EQ(f.backward_guard(p), arc);              // g1 = arc
      }
      // guards() at arm states (the tool point of random joint angles).
      for (int s = 0; s < 20; ++s) {
        const Vec q = V2(u(rng), u(rng));
        const Vec2 p = planar_point(robot.tool_point(q));
        const double arc = old[k].t.dot(p - old[k].v);
        double g[kGuardCount];
        guards(robot, fc, Mode{k, false}, q, dq, tau, g);
        EXPECT_EQ(g[0], k + 1 < m ? old[k].len - arc : 1.0);
        EXPECT_EQ(g[1], k > 0 ? arc : 1.0);
      }
    }
  }
}

// ---------------------------------------------------------------------------
// Spatial builder: the table and the wall
// ---------------------------------------------------------------------------

// Table z = 0 (normal +z), wall x = 0.6; the tool slides in +x along the
// table, then up the wall. The wall's normal may point either way: the sides
// come from the points inside the faces, not from the normals.
FaceChain table_wall(double wall_sign, const Vector3d& table_point = Vector3d(0.3, 0.0, 0.0),
                     const Vector3d& wall_point = Vector3d(0.6, 0.1, 0.3)) {
  return FaceChain::from_planes({{Vector3d(0, 0, 1), 0.0}, {Vector3d(wall_sign, 0, 0), wall_sign * 0.6}},
                                {table_point, wall_point});
}

TEST(FaceChainTest, TableWallPhiGuardsSignsAndTangents) {
  for (double ws : {-1.0, 1.0}) {
    SCOPED_TRACE("wall normal " + std::to_string(ws) + " x");
    const FaceChain fc = table_wall(ws);
    ASSERT_EQ(fc.dim(), 3);
    ASSERT_EQ(fc.face_count(), 2);
    const Face<3>& table = fc.face<3>(0);
    const Face<3>& wall = fc.face<3>(1);
    // phi: n . p - d, with the normal as given (normalised).
    EXPECT_EQ(table.phi(Vector3d(0.2, -0.4, 0.05)), 0.05);
    EXPECT_NEAR(wall.phi(Vector3d(0.55, 0.3, 0.2)), ws * (0.55 - 0.6), 1e-15);
    EXPECT_EQ(fc.rows(Mode{0, false}), 1);
    EXPECT_EQ(fc.rows(Mode{0, true}), 2);
    // The table's forward edge is the wall's plane, > 0 before it (x < 0.6)
    // whichever way the wall's normal points; no backward edge.
    ASSERT_TRUE(table.has_forward);
    EXPECT_FALSE(table.has_backward);
    EXPECT_NEAR(table.forward_guard(Vector3d(0.2, 0.3, 0.0)), 0.4, 1e-15);
    EXPECT_NEAR(table.forward_guard(Vector3d(0.7, -0.3, 0.0)), -0.1, 1e-15);
    EXPECT_NEAR(table.forward_guard(Vector3d(0.6, 0.5, 0.0)), 0.0, 1e-15);  // on the edge
    // The wall's backward edge is the table's plane, > 0 above it; no forward edge.
    ASSERT_TRUE(wall.has_backward);
    EXPECT_FALSE(wall.has_forward);
    EXPECT_NEAR(wall.backward_guard(Vector3d(0.6, 0.0, 0.3)), 0.3, 1e-15);
    EXPECT_NEAR(wall.backward_guard(Vector3d(0.6, 0.2, -0.1)), -0.1, 1e-15);
    // Tangents: +x on the table towards the wall; up the wall, away from the table.
    EXPECT_NEAR((table.tangent - Vector3d(1, 0, 0)).norm(), 0.0, 1e-15);
    EXPECT_NEAR((table.entry_tangent - Vector3d(1, 0, 0)).norm(), 0.0, 1e-15);
    EXPECT_NEAR((wall.entry_tangent - Vector3d(0, 0, 1)).norm(), 0.0, 1e-15);
    EXPECT_NEAR((wall.tangent - Vector3d(0, 0, 1)).norm(), 0.0, 1e-15);
  }
  // The other halves: the table beyond the wall (tool coming in -x), and the
  // wall going down past the table's edge (a convex edge).
  const FaceChain beyond = table_wall(-1.0, Vector3d(0.9, 0.0, 0.0), Vector3d(0.6, 0.0, 0.3));
  EXPECT_NEAR(beyond.face<3>(0).forward_guard(Vector3d(0.8, 0.0, 0.0)), 0.2, 1e-15);
  EXPECT_NEAR((beyond.face<3>(0).tangent - Vector3d(-1, 0, 0)).norm(), 0.0, 1e-15);
  const FaceChain down = table_wall(1.0, Vector3d(0.3, 0.0, 0.0), Vector3d(0.6, 0.0, -0.3));
  EXPECT_NEAR(down.face<3>(1).backward_guard(Vector3d(0.6, 0.0, -0.2)), 0.2, 1e-15);
  EXPECT_NEAR((down.face<3>(1).entry_tangent - Vector3d(0, 0, -1)).norm(), 0.0, 1e-15);
}

// A chain of three faces with slanted edges: each tangent lies in its face,
// across its edge, and runs towards the forward edge (the guard falls along
// it); each entry tangent runs away from the backward edge.
TEST(FaceChainTest, SlantedChainTangentsLieInTheFaceAcrossTheEdge) {
  const std::vector<FacePlane> planes = {
      {Vector3d(0.1, 0.2, 1.0), 0.05}, {Vector3d(-1.0, 0.3, 0.4), -0.5}, {Vector3d(0.2, -1.0, -0.3), -0.4}};
  // A point of each face (a point projected onto it), away from its edges.
  auto on_plane = [](const FacePlane& f, Vector3d x) {
    const Vector3d n = f.normal.normalized();
    return Vector3d(x - (n.dot(x) - f.offset_m / f.normal.norm()) * n);
  };
  const Vector3d x0 = on_plane(planes[0], Vector3d(0.2, 0.0, 0.0));
  const Vector3d x1 = on_plane(planes[1], Vector3d(0.6, 0.2, 0.4));
  const Vector3d x2 = on_plane(planes[2], Vector3d(0.7, 0.6, 0.8));
  const FaceChain fc = FaceChain::from_planes(planes, {x0, x1, x2});
  const std::vector<Vector3d> inside = {x0, x1, x2};
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE("face " + std::to_string(k));
    const Face<3>& f = fc.face<3>(k);
    EXPECT_NEAR(f.normal.norm(), 1.0, 1e-15);
    EXPECT_NEAR(f.phi(inside[k]), 0.0, 1e-15);
    EXPECT_NEAR(f.tangent.norm(), 1.0, 1e-15);
    EXPECT_NEAR(f.tangent.dot(f.normal), 0.0, 1e-15);
    EXPECT_NEAR(f.entry_tangent.dot(f.normal), 0.0, 1e-15);
    if (f.has_forward) {
      EXPECT_GT(f.forward_guard(inside[k]), 0.0);
      EXPECT_NEAR(f.tangent.dot(f.normal.cross(fc.face<3>(k + 1).normal)), 0.0, 1e-15);  // across the edge
      EXPECT_LT(f.forward_guard(inside[k] + 1e-3 * f.tangent), f.forward_guard(inside[k]));
      // The guard is the signed distance to the next face's plane along its normal.
      EXPECT_NEAR(std::abs(f.forward_guard(inside[k])), std::abs(fc.face<3>(k + 1).phi(inside[k])), 1e-14);
    }
    if (f.has_backward) {
      EXPECT_GT(f.backward_guard(inside[k]), 0.0);
      EXPECT_NEAR(f.entry_tangent.dot(f.normal.cross(fc.face<3>(k - 1).normal)), 0.0, 1e-15);
      EXPECT_GT(f.backward_guard(inside[k] + 1e-3 * f.entry_tangent), f.backward_guard(inside[k]));
      EXPECT_NEAR(std::abs(f.backward_guard(inside[k])), std::abs(fc.face<3>(k - 1).phi(inside[k])), 1e-14);
    }
  }
  EXPECT_EQ(fc.face<3>(0).entry_tangent, fc.face<3>(0).tangent);  // first face
  EXPECT_EQ(fc.face<3>(2).tangent, fc.face<3>(2).entry_tangent);  // last face
}

TEST(FaceChainTest, SpatialBuilderRefusesParallelNeighboursAndBadInput) {
  const Vector3d t(0.3, 0.0, 0.0), w(0.6, 0.0, 0.3);
  // Consecutive faces parallel: no edge between them.
  EXPECT_EQ(input_error_of([&] {
              FaceChain::from_planes({{Vector3d(0, 0, 1), 0.0}, {Vector3d(0, 0, 2), 0.5}}, {t, Vector3d(0.3, 0, 0.25)});
            }),
            "environment.faces[1].normal: (0, 0, 2): parallel to environment.faces[0].normal (0, 0, 1) "
            "(consecutive faces must meet at an edge)");
  EXPECT_EQ(input_error_of([&] {
              FaceChain::from_planes({{Vector3d(0, 0, 1), 0.0}, {Vector3d(0, 0, -1), 0.0}}, {t, t});
            }),
            "environment.faces[1].normal: (0, 0, -1): parallel to environment.faces[0].normal (0, 0, 1) "
            "(consecutive faces must meet at an edge)");
  // Parallel but not consecutive: fine (table, wall, a higher table).
  EXPECT_NO_THROW(FaceChain::from_planes(
      {{Vector3d(0, 0, 1), 0.0}, {Vector3d(-1, 0, 0), -0.6}, {Vector3d(0, 0, 1), 0.4}},
      {t, w, Vector3d(0.8, 0, 0.4)}));
  EXPECT_EQ(input_error_of([&] { FaceChain::from_planes({{Vector3d(0, 0, 0), 0.0}}, {t}); }),
            "environment.faces[0].normal: (0, 0, 0): must be nonzero and finite");
  EXPECT_EQ(input_error_of([&] {
              FaceChain::from_planes({{Vector3d(0, 0, 1), 0.0}, {Vector3d(-1, 0, NAN), -0.6}}, {t, w});
            }),
            "environment.faces[1].normal: (-1, 0, nan): must be nonzero and finite");
  EXPECT_EQ(input_error_of([&] { FaceChain::from_planes({{Vector3d(0, 0, 1), INFINITY}}, {t}); }),
            "environment.faces[0].offset_m: inf: not finite");
  EXPECT_EQ(input_error_of([&] { FaceChain::from_planes({{Vector3d(0, 0, 1), 0.0}}, {}); }),
            "environment.faces: 1 faces but 0 points inside them (one per face)");
  EXPECT_EQ(input_error_of([&] { table_wall(-1.0, Vector3d(0.3, 0.0, 0.01)); }),
            "environment.faces[0]: point (0.3, 0, 0.01) inside the face is 0.01 m off it (at most 1e-6 m)");
  EXPECT_EQ(input_error_of([&] { table_wall(-1.0, t, Vector3d(0.6, 0.0, 0.0)); }),
            "environment.faces[1]: point (0.6, 0, 0) inside the face lies on its edge with environment.faces[0] "
            "(give a point of the face away from its edges)");
  EXPECT_EQ(input_error_of([&] {
              FaceChain::from_planes({{Vector3d(0, 0, 1), 0.0}}, {t}, 0.5);
            }),
            "environment.restitution: 0.5: must be 0 on the bilateral guide (e > 0 needs a unilateral contact model, "
            "SPEC section 2)");
  EXPECT_EQ(input_error_of([&] { FaceChain::free_motion(4); }), "environment: free motion in 4 dimensions (2 or 3)");
}

// ---------------------------------------------------------------------------
// Free motion: no face, m = 0
// ---------------------------------------------------------------------------

TEST(FaceChainTest, FreeMotionSkipsTheConstraintSolve) {
  const FaceChain free2 = FaceChain::free_motion(2);
  EXPECT_EQ(free2.face_count(), 0);
  EXPECT_EQ(free2.rows(Mode{}), 0);
  EXPECT_EQ(FaceChain::free_motion(3).dim(), 3);
  ArmParameters three;
  three.link_lengths_m = {0.6, 0.5, 0.4};
  three.masses_kg = {1.0, 0.8, 0.5};
  for (const PlanarArm& arm : {PlanarArm(), PlanarArm(three)}) {
    const RobotModel robot(arm);
    const int n = robot.dof();
    SCOPED_TRACE(std::to_string(n) + " links");
    const Vec q = n == 2 ? V2(0.4, 1.3) : V3(0.4, 1.3, -0.2);
    const Vec dq = n == 2 ? V2(0.7, -0.5) : V3(0.7, -0.5, 0.2);
    const Vec tau = n == 2 ? V2(1.5, -2.0) : V3(1.5, -2.0, 0.3);
    EXPECT_EQ(constraint_rows(robot, free2, Mode{}, q).rows(), 0);
    const ConstrainedAcceleration ca = constrained_dynamics(robot, free2, Mode{}, q, dq, tau);
    // M ddq = tau - C dq - G.
    const Vec expect = Eigen::LLT<Mat>(robot.mass_matrix(q)).solve(Vec(tau - robot.coriolis_vector(q, dq) - robot.gravity(q)));
    ExpectVecNear(ca.ddq, expect, 1e-12, "ddq");
    EXPECT_EQ(ca.lambda.size(), 0);
    ExpectVecNear(ca.f, Vec::Zero(n), 0.0, "f");
    Vec ddq(n);
    EXPECT_TRUE(constrained_acceleration(robot, free2, Mode{}, q.data(), dq.data(), tau.data(), ddq.data()));
    ExpectVecNear(ddq, ca.ddq, 0.0, "constrained_acceleration");
    ExpectVecNear(impact(robot, free2, Mode{}, q, dq, 0.0), dq, 0.0, "impact");
    double g[kGuardCount];
    guards(robot, free2, Mode{}, q, dq, tau, g);
    EXPECT_EQ(g[0], 1.0);
    EXPECT_EQ(g[1], 1.0);
  }
}

// tau = 0, no face: the energy of the arm swinging under gravity is conserved
// up to the integrator's tolerance (accurate mode: rtol 1e-10; measured drift
// 3e-13 J of 21 J). The arm falls through the stretched pose (closest sample:
// |sin(q1 - q2)| = 1.3e-3, the singularity stop is at 4e-5).
TEST(FaceChainTest, PassiveFreeMotionConservesEnergy) {
  Scenario sc = load_default_scenario({"controller.type=none", "simulation.duration_s=2"});
  SystemModel sys = build_system(sc);
  sys.guide = FaceChain::free_motion(2);
  InitialState init;
  init.q = V2(0.4, 1.3);
  init.dq = V2(0.5, -1.0);
  const SimulationResult res = simulate(sys, sc.simulation, init);
  ASSERT_TRUE(res.ok()) << res.message;
  ASSERT_GT(res.trace.samples.size(), 1000u);
  EXPECT_TRUE(std::none_of(res.trace.events.begin(), res.trace.events.end(),
                           [](const Event& e) { return e.kind == EventKind::constraint_switch; }));
  const RobotModel& robot = sys.plant;
  auto energy = [&](const Sample& s) { return robot.kinetic_energy(s.q, s.dq) + robot.potential_energy(s.q); };
  const double e0 = energy(res.trace.samples.front());
  double drift = 0.0, swing = 0.0;
  for (const Sample& s : res.trace.samples) {
    drift = std::max(drift, std::abs(energy(s) - e0));
    swing = std::max(swing, robot.kinetic_energy(s.q, s.dq));
    EXPECT_EQ(s.phi, 0.0);
  }
  EXPECT_GT(swing, 1.0);  // it does move
  EXPECT_LT(drift, 1e-10 * (1.0 + std::abs(e0))) << "energy drift " << drift << " J of " << e0 << " J";
}

// A face chain of another dimension than the robot's tool point is refused at the start.
TEST(FaceChainTest, RunRefusesFacesOfAnotherDimension) {
  Scenario sc = load_default_scenario({"controller.type=none", "simulation.duration_s=0.1"});
  SystemModel sys = build_system(sc);
  sys.guide = table_wall(-1.0);
  EXPECT_EQ(input_error_of([&] { simulate(sys, sc.simulation, initial_state(sc)); }),
            "environment: faces in 3-D task space for a robot whose tool point is 2-D");
}

// ---------------------------------------------------------------------------
// A spatial chain on the table and the wall (the d = 3 code paths)
// ---------------------------------------------------------------------------

// A 3-joint elbow arm (yaw about z, shoulder and elbow about y), as in
// tests/test_kdl_chain.cpp but in natural frames.
ChainDescription elbow_arm() {
  ChainDescription d;
  d.robot_name = "elbow";
  d.base_link = "base";
  auto joint = [](const char* name, const char* link, Vector3d origin, Vector3d axis, double m, Vector3d com,
                  Vector3d inertia) {
    ChainJoint j;
    j.name = name;
    j.origin_xyz_m = origin;
    j.axis = axis;
    j.child.name = link;
    j.child.mass_kg = m;
    j.child.com_xyz_m = com;
    j.child.ixx = inertia.x(), j.child.iyy = inertia.y(), j.child.izz = inertia.z();
    return j;
  };
  d.joints = {joint("yaw", "link1", Vector3d::Zero(), Vector3d::UnitZ(), 3.0, Vector3d(0, 0, 0.2), Vector3d(0.02, 0.025, 0.03)),
              joint("shoulder", "link2", Vector3d(0, 0, 0.4), Vector3d::UnitY(), 2.0, Vector3d(0.22, 0, 0),
                    Vector3d(0.004, 0.05, 0.048)),
              joint("elbow", "link3", Vector3d(0.5, 0, 0), Vector3d::UnitY(), 1.5, Vector3d(0.18, 0, 0),
                    Vector3d(0.003, 0.03, 0.029))};
  d.tool_offset_m = {0.45, 0.0, 0.0};
  d.gravity_m_per_s2 = {0.0, 0.0, -9.81};
  return d;
}

struct SpatialCase {
  RobotModel robot{KdlChain(elbow_arm())};
  Vec q0 = V3(0.3, 0.6, 0.9);
  Vector3d p0;
  FaceChain faces = FaceChain::free_motion(3);
  SpatialCase() {
    const TaskVec p = robot.tool_point(q0);
    p0 = Vector3d(p[0], p[1], p[2]);
    // The table through the tool point, the wall 0.1 m ahead in +x (normal -x).
    faces = FaceChain::from_planes({{Vector3d(0, 0, 1), p0.z()}, {Vector3d(-1, 0, 0), -(p0.x() + 0.1)}},
                                   {p0, Vector3d(p0.x() + 0.1, p0.y(), p0.z() + 0.2)});
  }
};

TEST(FaceChainTest, SpatialChainConstrainedDynamicsImpactAndGuards) {
  const SpatialCase c;
  const RobotModel& robot = c.robot;
  ASSERT_EQ(robot.task_dim(), 3);
  const Vec& q = c.q0;
  const Vec dq = V3(0.4, -0.7, 0.5), tau = V3(1.0, -2.0, 0.5);
  const TaskJac jac = robot.tool_jacobian(q);
  // Rows: the table's is the z row of J, the wall's -(the x row).
  const ConstraintMat a0 = constraint_rows(robot, c.faces, Mode{0, false}, q);
  ASSERT_EQ(a0.rows(), 1);
  ExpectVecNear(a0.row(0).transpose(), jac.row(2).transpose(), 1e-15, "table row");
  const ConstraintMat ac = constraint_rows(robot, c.faces, Mode{0, true}, q);
  ASSERT_EQ(ac.rows(), 2);
  ExpectVecNear(ac.row(1).transpose(), -jac.row(0).transpose(), 1e-15, "wall row");
  // Both equations of the constrained motion, on the table and in the corner.
  const double wb = c.faces.baumgarte_rate_per_s();
  const Mat mm = robot.mass_matrix(q);
  const Vec h = robot.coriolis_vector(q, dq) + robot.gravity(q);
  const TaskVec jdq = robot.tool_jdot_qdot(q, dq);
  const double phi_wall = 0.1;  // the tool is 0.1 m before the wall
  for (const Mode& mode : {Mode{0, false}, Mode{0, true}}) {
    SCOPED_TRACE("sigma " + std::to_string(mode.sigma()));
    const ConstraintMat a = constraint_rows(robot, c.faces, mode, q);
    const ConstrainedAcceleration ca = constrained_dynamics(robot, c.faces, mode, q, dq, tau);
    ExpectVecNear(mm * ca.ddq - a.transpose() * ca.lambda, tau - h, 1e-10, "M ddq - A' lambda = tau - h");
    const double rhs_table = -jdq[2] - 2.0 * wb * a.row(0).dot(dq);  // phi = 0 on the table
    EXPECT_NEAR(a.row(0).dot(ca.ddq), rhs_table, 1e-10);
    if (mode.corner) {
      const double rhs_wall = jdq[0] - 2.0 * wb * a.row(1).dot(dq) - wb * wb * phi_wall;
      EXPECT_NEAR(a.row(1).dot(ca.ddq), rhs_wall, 1e-9);
    }
    ExpectVecNear(ca.f, a.transpose() * ca.lambda, 1e-12, "f = A' lambda");
    Vec ddq(3);
    EXPECT_TRUE(constrained_acceleration(robot, c.faces, mode, q.data(), dq.data(), tau.data(), ddq.data()));
    ExpectVecNear(ddq, ca.ddq, 0.0, "constrained_acceleration");
  }
  // The impact onto the wall, and into the corner, removes exactly the normal
  // velocity: A dq+ = 0 and M (dq+ - dq-) in the range of A'.
  for (const Mode& mode : {Mode{1, false}, Mode{0, true}}) {
    SCOPED_TRACE("impact into sigma " + std::to_string(mode.sigma()));
    const ConstraintMat a = constraint_rows(robot, c.faces, mode, q);
    ASSERT_GT(a.rows() ? (a * dq).cwiseAbs().maxCoeff() : 0.0, 0.1);
    const Vec dqp = impact(robot, c.faces, mode, q, dq, 0.0);
    ExpectVecNear(a * dqp, Vec::Zero(a.rows()), 1e-12, "A dq+");
    const Vec r = mm * (dqp - dq);
    const Eigen::VectorXd mu = (a * a.transpose()).ldlt().solve(Eigen::VectorXd(a * r));
    ExpectVecNear(r, a.transpose() * mu, 1e-12, "M (dq+ - dq-) = A' mu");
    // A velocity along the face is kept.
    ExpectVecNear(impact(robot, c.faces, mode, q, dqp, 0.0), dqp, 1e-12, "tangential dq unchanged");
  }
  // Guards: on the table the wall is 0.1 m ahead, no backward edge; on the
  // wall the tool is on the table's plane (the backward edge).
  double g[kGuardCount];
  guards(robot, c.faces, Mode{0, false}, q, dq, tau, g);
  EXPECT_NEAR(g[0], 0.1, 1e-15);
  EXPECT_EQ(g[1], 1.0);
  guards(robot, c.faces, Mode{1, false}, q, dq, tau, g);
  EXPECT_EQ(g[0], 1.0);
  EXPECT_NEAR(g[1], 0.0, 1e-15);
  guards(robot, c.faces, Mode{0, true}, q, dq, tau, g);
  EXPECT_TRUE(std::isfinite(g[0]) && std::isfinite(g[1]));
}

// A passive run of the spatial chain from rest on the table: gravity slides
// the tool along it; every sample keeps |phi| <= 1e-8 m (accurate mode).
TEST(FaceChainTest, SpatialChainPassiveRunStaysOnTheTable) {
  const SpatialCase c;
  ReferenceParameters rp;
  rp.waypoints_m = {TaskVec(c.p0), TaskVec(Vector3d(c.p0 + Vector3d(0.05, 0.0, 0.0)))};
  rp.q_seed_rad = {c.q0[0], c.q0[1], c.q0[2]};
  ControllerParameters cp;
  cp.type = ControllerType::none;
  cp.mb = {0.2, 0.2, 0.2};
  cp.bhat0 = {0.0, 0.0, 0.0};
  const SystemModel sys{c.robot, c.faces, Reference(rp, c.robot), ControlLaw(cp, c.robot), SensorModel(SensorParameters{})};
  SimulationOptions opt;
  opt.duration_s = 0.5;
  InitialState init;
  init.q = c.q0;
  const SimulationResult res = simulate(sys, opt, init);
  ASSERT_TRUE(res.ok()) << res.message;
  ASSERT_GT(res.trace.samples.size(), 400u);
  double worst = 0.0, moved = 0.0;
  for (const Sample& s : res.trace.samples) {
    worst = std::max(worst, s.phi);
    moved = std::max(moved, (Vector3d(s.p[0], s.p[1], s.p[2]) - c.p0).norm());
  }
  EXPECT_LE(worst, 1e-8);
  EXPECT_GT(moved, 1e-3);  // it does slide
}

}  // namespace
}  // namespace switchtune
