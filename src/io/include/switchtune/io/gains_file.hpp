#pragma once
/// @file gains_file.hpp
/// The gains file shared by the tuner (writes it) and the verifier (reads it):
///
///     controller:            # any subset of the scenario's controller fields
///       type: robust_adaptive
///       gamma: 10
///       epsilon: 0.01
///       kd: 30
///       eta: 1
///       mb: [0.2, 0.2]
///     source: "paper, section IV"   # where the gains came from (free text)

#include <string>
#include <vector>

#include "switchtune/core/gains.hpp"

namespace switchtune {

struct GainsFile {
  std::vector<std::string> overrides;  ///< "controller.gamma=10", ... in file order
  std::string source;                  ///< free text
  std::string path;
};

/// Read a gains file. @throws InputError naming the file and field
/// (missing file, malformed YAML, unknown field, wrong type).
GainsFile load_gains_file(const std::string& path);
/// Parse the text of a gains file; `path` names it in messages (and in the
/// result). load_gains_file reads the file and calls this. @throws InputError.
GainsFile parse_gains(const std::string& yaml_text, const std::string& path);

/// The text of a gains file: the controller type, the gains in the gain
/// table's order (gains.hpp), and where they came from.
std::string gains_yaml(const std::string& type, const Gains& g, const std::string& source);

}  // namespace switchtune
