#pragma once
/// @file urdf.hpp
/// Reading a robot from a URDF file: the serial chain between two of its links
/// as a core ChainDescription (which KdlChain evaluates). The file is
/// untrusted input (design/general-robots.md section 2.5): it is read through
/// read_input_file (size cap), only <robot>, <link>/<inertial> and <joint> are
/// used, meshes, textures and package:// URIs are never opened, and every
/// problem is an InputError that names the file, the element and the value.

#include <Eigen/Core>

#include <string>

#include "switchtune/core/kdl_chain.hpp"

namespace switchtune {

/// What to take from a URDF, and what a URDF does not say.
struct UrdfChainOptions {
  std::string base_link;  ///< the fixed base: its frame is the world frame
  std::string tip_link;   ///< the last link, below base_link
  Eigen::Vector3d tool_offset_m = Eigen::Vector3d::Zero();      ///< tool point in tip_link's frame
  Eigen::Vector3d gravity_m_per_s2{0.0, 0.0, -9.81};           ///< in base_link's frame
};

/// The chain base_link -> tip_link of the URDF `text`; `source` names it in
/// messages ("FILE: joint 'j3': type 'floating': unsupported joint type ...").
/// Only the joints on that path count: branches off it (other arms, fingers)
/// and links above base_link are ignored, with their masses. The joints'
/// <dynamics>, <safety_controller> and <calibration> are not read either.
/// @throws InputError if the text is not a URDF, a link is missing, tip_link
/// is not below base_link, a joint on the path is floating, planar or a mimic,
/// or the result is not a valid ChainDescription (e.g. a non-physical inertia).
ChainDescription parse_urdf(const std::string& text, const std::string& source, const UrdfChainOptions& options);

/// parse_urdf of the file at `path` (at most kMaxInputFileBytes, scenario.hpp).
ChainDescription load_urdf_file(const std::string& path, const UrdfChainOptions& options);

}  // namespace switchtune
