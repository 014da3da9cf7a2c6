// Unit tests of the URDF loader (io/urdf.hpp): data/robots/paper_2link.urdf
// read into the description it should give; a URDF with turned frames equals
// the same chain written as a ChainDescription; branches; and the bad-input
// battery of design/general-robots.md section 2.5 (each message names the
// file, the element and the value), including that mesh, texture and
// package:// URIs are never opened (watched with inotify).

#include <gtest/gtest.h>

#include <sys/inotify.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "switchtune/core/kdl_chain.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/io/urdf.hpp"
#include "test_support.hpp"

// The public headers hide the libraries (kdl_chain.hpp and urdf.hpp keep KDL,
// urdfdom and TinyXML out): a consumer needs none of their headers.
#if defined(KDL_CHAIN_HPP) || defined(URDF_INTERFACE_MODEL_H) || defined(TINYXML_INCLUDED)
#error "a public header includes KDL, urdfdom or TinyXML"
#endif

namespace switchtune {
namespace {

namespace fs = std::filesystem;
using switchtune_test::input_error_of;
using switchtune_test::TempDir;
using switchtune_test::write_text;

const std::string kPaperUrdf = std::string(SWITCHTUNE_SOURCE_DIR) + "/data/robots/paper_2link.urdf";

UrdfChainOptions options(const std::string& base, const std::string& tip) {
  UrdfChainOptions o;
  o.base_link = base;
  o.tip_link = tip;
  return o;
}

// A link with a point mass or a full inertial.
std::string link(const std::string& name, const std::string& inertial = "") {
  return "<link name=\"" + name + "\">" + inertial + "</link>\n";
}
std::string inertial(const std::string& mass, const std::string& tensor, const std::string& origin = "0 0 0") {
  return "<inertial><origin xyz=\"" + origin + "\"/><mass value=\"" + mass + "\"/><inertia " + tensor + "/></inertial>";
}
const std::string kUnit = "ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"";
std::string joint(const std::string& name, const std::string& type, const std::string& parent, const std::string& child,
                  const std::string& extra = "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"2\"/>") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" + child +
         "\"/><origin xyz=\"0 0 0.5\"/>" + extra + "</joint>\n";
}
std::string robot(const std::string& body) { return "<?xml version=\"1.0\"?>\n<robot name=\"test\">\n" + body + "</robot>\n"; }

// base -> a -> b, two revolute joints.
std::string two_link(const std::string& a_inertial = inertial("1", kUnit), const std::string& j2_type = "revolute") {
  return robot(link("base") + joint("j1", "revolute", "base", "a") + link("a", a_inertial) + joint("j2", j2_type, "a", "b") +
               link("b", inertial("1", kUnit)));
}

TEST(UrdfTest, PaperArmFileGivesItsDescription) {
  UrdfChainOptions o = options("base", "link2");
  o.tool_offset_m = {0.0, 1.0, 0.0};
  o.gravity_m_per_s2 = {0.0, -9.8, 0.0};
  const ChainDescription d = load_urdf_file(kPaperUrdf, o);
  EXPECT_EQ(d.source, kPaperUrdf);
  EXPECT_EQ(d.robot_name, "paper_2link");
  EXPECT_EQ(d.base_link, "base");
  ASSERT_EQ(d.joints.size(), 2u);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  for (int i = 0; i < 2; ++i) {
    const ChainJoint& j = d.joints[i];
    EXPECT_EQ(j.name, "joint" + std::to_string(i + 1));
    EXPECT_EQ(j.type, ChainJointType::continuous);
    EXPECT_EQ(j.origin_xyz_m, i == 0 ? zero : Eigen::Vector3d(0.0, 1.0, 0.0));
    EXPECT_EQ(j.origin_rpy_rad, zero);
    EXPECT_EQ(j.axis, Eigen::Vector3d(0.0, 0.0, -1.0));
    EXPECT_FALSE(j.limits.has_value());
    EXPECT_EQ(j.child.name, "link" + std::to_string(i + 1));
    EXPECT_EQ(j.child.mass_kg, 1.0);
    EXPECT_EQ(j.child.com_xyz_m, Eigen::Vector3d(0.0, 1.0, 0.0));
    EXPECT_EQ(j.child.com_rpy_rad, zero);
    EXPECT_EQ(j.child.ixx + j.child.iyy + j.child.izz, 0.0);  // point masses
  }
  EXPECT_EQ(d.tool_offset_m, Eigen::Vector3d(0.0, 1.0, 0.0));
  EXPECT_EQ(d.gravity_m_per_s2, Eigen::Vector3d(0.0, -9.8, 0.0));
}

// Origins with rpy, an inertial frame with rpy and products of inertia, and
// limits: the URDF gives the same chain as the description written directly.
TEST(UrdfTest, TurnedFramesAndInertialsMapAsADescriptionSaysThem) {
  const std::string text = robot(
      link("world") + link("base") +
      "<joint name=\"mount\" type=\"fixed\"><parent link=\"world\"/><child link=\"base\"/></joint>\n" +
      "<joint name=\"yaw\" type=\"revolute\"><parent link=\"base\"/><child link=\"l1\"/>"
      "<origin xyz=\"0 0 0.3\" rpy=\"0 0 0.25\"/><axis xyz=\"0 0 1\"/><limit lower=\"-2.5\" upper=\"2.5\" effort=\"150\" velocity=\"3.15\"/></joint>\n" +
      link("l1", "<inertial><origin xyz=\"0.01 -0.02 0.1\" rpy=\"0.1 0.2 0.3\"/><mass value=\"3.7\"/>"
                 "<inertia ixx=\"0.0102\" ixy=\"0.0003\" ixz=\"-0.0002\" iyy=\"0.0101\" iyz=\"0.0001\" izz=\"0.0066\"/></inertial>") +
      "<joint name=\"pitch\" type=\"continuous\"><parent link=\"l1\"/><child link=\"l2\"/>"
      "<origin xyz=\"0.1 0 0.05\" rpy=\"1.5707963267948966 0 -0.4\"/><axis xyz=\"0 1 1\"/></joint>\n" +
      link("l2", "<inertial><origin xyz=\"0.2 0 0\" rpy=\"-0.3 1.4 2.0\"/><mass value=\"8.4\"/>"
                 "<inertia ixx=\"0.02\" ixy=\"0\" ixz=\"0\" iyy=\"0.33\" iyz=\"0\" izz=\"0.33\"/></inertial>") +
      "<joint name=\"slide\" type=\"prismatic\"><parent link=\"l2\"/><child link=\"l3\"/>"
      "<origin xyz=\"0.4 0 0\" rpy=\"0 -1.5 0\"/><axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"0.2\" effort=\"50\" velocity=\"0.5\"/></joint>\n" +
      link("l3", inertial("1.2", kUnit, "0.05 0 0")));
  UrdfChainOptions o = options("base", "l3");
  o.tool_offset_m = {0.0, 0.0, 0.1};
  const ChainDescription d = parse_urdf(text, "turned.urdf", o);
  ASSERT_EQ(d.joints.size(), 3u);  // the fixed mount is above base
  EXPECT_EQ(d.dof(), 3);
  EXPECT_EQ(d.joints[0].type, ChainJointType::revolute);
  EXPECT_EQ(d.joints[1].type, ChainJointType::continuous);
  EXPECT_EQ(d.joints[2].type, ChainJointType::prismatic);
  ASSERT_TRUE(d.joints[0].limits.has_value());
  EXPECT_EQ(d.joints[0].limits->lower, -2.5);
  EXPECT_EQ(d.joints[0].limits->upper, 2.5);
  EXPECT_EQ(d.joints[0].limits->velocity, 3.15);
  EXPECT_EQ(d.joints[0].limits->effort, 150.0);
  EXPECT_FALSE(d.joints[1].limits.has_value());  // continuous without <limit>
  EXPECT_EQ(d.joints[1].axis, Eigen::Vector3d(0.0, 1.0, 1.0));
  EXPECT_EQ(d.joints[0].child.ixy, 0.0003);
  EXPECT_EQ(d.joints[0].child.ixz, -0.0002);
  // rpy through urdfdom's quaternion and back: equal to rounding.
  EXPECT_LE((d.joints[1].origin_rpy_rad - Eigen::Vector3d(std::numbers::pi / 2.0, 0.0, -0.4)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LE((d.joints[1].child.com_rpy_rad - Eigen::Vector3d(-0.3, 1.4, 2.0)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LE((d.joints[2].origin_rpy_rad - Eigen::Vector3d(0.0, -1.5, 0.0)).cwiseAbs().maxCoeff(), 1e-15);

  // The same numbers written as a description: same dynamics.
  ChainDescription w = d;
  w.joints[0].origin_rpy_rad = {0.0, 0.0, 0.25};
  w.joints[1].origin_rpy_rad = {std::numbers::pi / 2.0, 0.0, -0.4};
  w.joints[1].child.com_rpy_rad = {-0.3, 1.4, 2.0};
  w.joints[0].child.com_rpy_rad = {0.1, 0.2, 0.3};
  w.joints[2].origin_rpy_rad = {0.0, -1.5, 0.0};
  const KdlChain from_urdf(d), written(w);
  Vec q(3), dq(3);
  q << 0.3, -1.1, 0.12;
  dq << 0.7, -0.2, 0.3;
  KdlTerms a, b;
  from_urdf.terms(q, dq, a);
  written.terms(q, dq, b);
  EXPECT_LE((a.M - b.M).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LE((a.h - b.h).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((a.p - b.p).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(UrdfTest, OnlyThePathFromBaseToTipIsUsed) {
  // base -> a -> b is the chain; a carries a finger (a floating joint: would be
  // unsupported on the path) and base a second arm; neither counts.
  const std::string branches =
      link("base") + joint("j1", "revolute", "base", "a") + link("a", inertial("1", kUnit)) + joint("j2", "revolute", "a", "b") +
      link("b", inertial("1", kUnit)) + joint("finger", "floating", "a", "f", "") + link("f", inertial("50", kUnit)) +
      joint("other", "revolute", "base", "c") + link("c", inertial("7", kUnit));
  const ChainDescription with = parse_urdf(robot(branches), "tree.urdf", options("base", "b"));
  const ChainDescription without = parse_urdf(two_link(), "chain.urdf", options("base", "b"));
  ASSERT_EQ(with.joints.size(), 2u);
  EXPECT_EQ(with.joints[0].name, "j1");
  EXPECT_EQ(with.joints[1].name, "j2");
  Vec q(2);
  q << 0.4, -0.8;
  Mat m1, m2;
  KdlChain(with).mass_matrix(q, m1);
  KdlChain(without).mass_matrix(q, m2);
  EXPECT_EQ(m1, m2);
  // A chain that starts below the root: a -> b only.
  EXPECT_EQ(parse_urdf(robot(branches), "tree.urdf", options("a", "b")).joints.size(), 1u);
  // Siblings: c is not below b.
  const std::string msg = input_error_of([&] { parse_urdf(robot(branches), "tree.urdf", options("b", "c")); });
  EXPECT_EQ(msg, "tree.urdf: tip_link 'c' is not below base_link 'b' (their paths to the root meet at link 'base')");
}

// Mesh, texture and package:// URIs are never opened: the folder they point
// to is watched with inotify while the URDF loads (and, as a check of the
// watch, while this test opens one of them itself).
TEST(UrdfTest, MeshAndPackageUrisAreNeverOpened) {
  TempDir tmp;
  const fs::path meshes = tmp / "meshes";
  fs::create_directories(meshes);
  for (const char* f : {"link.stl", "link.dae", "texture.png"}) write_text(meshes / f, "solid nothing\n");
  const std::string abs = (meshes / "link.stl").string();
  const std::string visual = "<visual><geometry><mesh filename=\"file://" + abs +
                             "\" scale=\"1 1 1\"/></geometry><material name=\"m\"><texture filename=\"" +
                             (meshes / "texture.png").string() + "\"/></material></visual>"
                             "<visual><geometry><mesh filename=\"package://robot_description/meshes/link.dae\"/></geometry></visual>"
                             "<visual><geometry><mesh filename=\"meshes/link.dae\"/></geometry></visual>"
                             "<collision><geometry><mesh filename=\"" + abs + "\"/></geometry></collision>";
  const std::string text = robot(link("base", visual) + joint("j1", "revolute", "base", "a") +
                                 link("a", inertial("1", kUnit) + visual) + joint("j2", "revolute", "a", "b") +
                                 link("b", inertial("1", kUnit) + visual));
  write_text(tmp / "robot.urdf", text);

  const int fd = inotify_init1(IN_NONBLOCK);
  ASSERT_GE(fd, 0);
  ASSERT_GE(inotify_add_watch(fd, meshes.c_str(), IN_OPEN | IN_ACCESS), 0);
  auto events = [&] {
    alignas(inotify_event) char buf[4096];
    long total = 0;
    for (;;) {
      const ssize_t r = read(fd, buf, sizeof buf);
      if (r <= 0) break;
      total += r;
    }
    return total;
  };
  // From the URDF's own folder, so that a relative mesh path would resolve.
  const fs::path cwd = fs::current_path();
  fs::current_path(tmp.path());
  const ChainDescription d = load_urdf_file((tmp / "robot.urdf").string(), options("base", "b"));
  fs::current_path(cwd);
  EXPECT_EQ(d.dof(), 2);
  EXPECT_EQ(events(), 0) << "the loader opened a file in " << meshes;
  { std::ifstream open_it(abs); }
  EXPECT_GT(events(), 0) << "the inotify watch did not see this test open " << abs;
  close(fd);
}

TEST(UrdfTest, FileLargerThanTheInputLimitIsRefused) {
  TempDir tmp;
  const fs::path p = tmp / "big.urdf";
  write_text(p, two_link());
  fs::resize_file(p, kMaxInputFileBytes + 1);
  const std::string msg = input_error_of([&] { load_urdf_file(p.string(), options("base", "b")); });
  EXPECT_EQ(msg, p.string() + ": " + std::to_string(kMaxInputFileBytes + 1) + " bytes: larger than the limit of " +
                     std::to_string(kMaxInputFileBytes) + " bytes for a URDF file");
  EXPECT_EQ(input_error_of([&] { load_urdf_file((tmp / "none.urdf").string(), options("base", "b")); }),
            (tmp / "none.urdf").string() + ": cannot open the URDF file");
}

// The battery: each case a URDF text, the links asked for and what the message
// must say (the file first; then element and value).
struct BadCase {
  const char* name;
  std::string text;
  std::string base, tip;
  std::vector<std::string> expect;
};

std::vector<BadCase> bad_cases() {
  const std::string psd_broken = "ixx=\"1\" ixy=\"2\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"";
  const std::string triangle = "ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"3\"";
  return {
      {"malformed_xml", "<robot name=\"x\"><link name=\"base\"></robot>", "base", "b", {"bad.urdf: not a valid URDF: urdfdom: "}},
      {"not_a_robot", "<?xml version=\"1.0\"?><robt name=\"x\"/>", "base", "b", {"bad.urdf: not a valid URDF: urdfdom: ", "robot"}},
      {"empty", "", "base", "b", {"bad.urdf: not a valid URDF"}},
      {"missing_base", two_link(), "bsae", "b", {"bad.urdf: base_link 'bsae': no such link in robot 'test' (did you mean 'base'?)"}},
      {"missing_tip", two_link(), "base", "tool0", {"bad.urdf: tip_link 'tool0': no such link in robot 'test'"}},
      {"tip_above_base", two_link(), "b", "a", {"bad.urdf: tip_link 'a' is not below base_link 'b' (their paths to the root meet at link 'a')"}},
      {"tip_is_base", two_link(), "a", "a", {"bad.urdf: tip_link 'a' is base_link: the chain has no joints"}},
      {"not_psd", two_link(inertial("1", psd_broken)), "base", "b",
       {"bad.urdf: link 'a': inertia (ixx 1, ixy 2, ixz 0, iyy 1, iyz 0, izz 1): not positive semidefinite (principal moment -1 < 0)"}},
      {"triangle", two_link(inertial("1", triangle)), "base", "b",
       {"bad.urdf: link 'a': inertia (ixx 1, ixy 0, ixz 0, iyy 1, iyz 0, izz 3): principal moments 1, 1, 3 break the triangle inequality"}},
      {"nan_inertia", two_link(inertial("1", "ixx=\"nan\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"")), "base", "b",
       {"bad.urdf: link 'a': <inertial>: <inertia> ixx \"nan\": not a finite number"}},
      {"nan_mass", two_link(inertial("nan", kUnit)), "base", "b", {"bad.urdf: link 'a': <inertial>: <mass> value \"nan\": not a finite number"}},
      {"huge_mass", two_link(inertial("1e999", kUnit)), "base", "b", {"bad.urdf: link 'a': <inertial>: <mass> value \"1e999\": not a finite number"}},
      {"inf_com", two_link(inertial("1", kUnit, "0 inf 0")), "base", "b",
       {"bad.urdf: link 'a': <inertial>: <origin> xyz \"0 inf 0\": not a finite number triple"}},
      {"nan_axis",
       robot(link("base") + joint("j1", "revolute", "base", "a", "<axis xyz=\"0 nan 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>") +
             link("a", inertial("1", kUnit))),
       "base", "a", {"bad.urdf: joint 'j1': <axis> xyz \"0 nan 1\": not a finite number triple"}},
      {"word_limit",
       robot(link("base") + joint("j1", "revolute", "base", "a", "<axis xyz=\"0 0 1\"/><limit lower=\"-pi\" upper=\"1\" effort=\"1\" velocity=\"1\"/>") +
             link("a", inertial("1", kUnit))),
       "base", "a", {"bad.urdf: joint 'j1': <limit> lower \"-pi\": not a finite number"}},
      // urdfdom logs an error for this and still returns a model (the link massless): refused all the same.
      {"urdfdom_error_with_model", two_link("<inertial><mass value=\"1\"/></inertial>"), "base", "b",
       {"bad.urdf: not a valid URDF: urdfdom: "}},
      {"negative_mass", two_link(inertial("-2", kUnit)), "base", "b", {"bad.urdf: link 'a': mass -2: must be in [0, 1000000] kg"}},
      {"floating", two_link(inertial("1", kUnit), "floating"), "base", "b",
       {"bad.urdf: joint 'j2': type 'floating': unsupported joint type (supported: revolute, continuous, prismatic, fixed)"}},
      {"planar", two_link(inertial("1", kUnit), "planar"), "base", "b",
       {"bad.urdf: joint 'j2': type 'planar': unsupported joint type"}},
      {"mimic",
       robot(link("base") + joint("j1", "revolute", "base", "a") + link("a", inertial("1", kUnit)) +
             joint("j2", "revolute", "a", "b",
                   "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/><mimic joint=\"j1\"/>") +
             link("b", inertial("1", kUnit))),
       "base", "b", {"bad.urdf: joint 'j2': mimic of joint 'j1': unsupported"}},
      {"limits_reversed",
       robot(link("base") + joint("j1", "revolute", "base", "a", "<axis xyz=\"0 0 1\"/><limit lower=\"1\" upper=\"-1\" effort=\"1\" velocity=\"1\"/>") +
             link("a", inertial("1", kUnit))),
       "base", "a", {"bad.urdf: joint 'j1': limit lower 1, upper -1: needs lower <= upper"}},
      {"zero_axis", robot(link("base") + joint("j1", "revolute", "base", "a", "<axis xyz=\"0 0 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>") +
                          link("a", inertial("1", kUnit))),
       "base", "a", {"bad.urdf: "}},
      {"all_fixed", robot(link("base") + joint("j1", "fixed", "base", "a", "") + link("a", inertial("1", kUnit))), "base", "a",
       {"bad.urdf: the chain from base_link 'base' has 0 moving joints: needs 1..8"}},
  };
}

TEST(UrdfTest, BadInputBatteryNamesFileElementAndValue) {
  for (const BadCase& c : bad_cases()) {
    const std::string msg = input_error_of([&] { parse_urdf(c.text, "bad.urdf", options(c.base, c.tip)); });
    EXPECT_EQ(msg.rfind("bad.urdf: ", 0), 0u) << c.name << ": " << msg;
    for (const std::string& e : c.expect) EXPECT_NE(msg.find(e), std::string::npos) << c.name << ": " << msg;
    std::printf("[ message ] %s: %s\n", c.name, msg.c_str());
  }
}

// urdfdom prints nothing: its console output is captured into our messages.
TEST(UrdfTest, NothingIsPrinted) {
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  for (const BadCase& c : bad_cases()) (void)input_error_of([&] { parse_urdf(c.text, "bad.urdf", options(c.base, c.tip)); });
  // A joint without an axis makes urdfdom warn ("defaulting to (1,0,0)").
  (void)parse_urdf(robot(link("base") + joint("j1", "continuous", "base", "a", "") + link("a", inertial("1", kUnit))), "ok.urdf",
                   options("base", "a"));
  const std::string out = testing::internal::GetCapturedStdout();
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
}

}  // namespace
}  // namespace switchtune
