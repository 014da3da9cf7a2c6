#pragma once
/// @file scenario.hpp
/// Scenario files (YAML): every input of a run, with documented defaults
/// (docs/scenario.md). Parsing rejects unknown fields (with a did-you-mean),
/// wrong types and out-of-range values with one InputError whose message
/// names the file, the field and the value. The functions on yaml-cpp's
/// and nlohmann-json's types are in scenario_yaml.hpp.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "switchtune/core/metrics.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/io/input_file.hpp"

namespace switchtune {

/// A robot from a URDF (robot.urdf and the fields beside it, docs/scenario.md):
/// the serial chain base_link -> tip_link, evaluated with KDL.
struct UrdfRobot {
  std::string path;  ///< the URDF file, resolved; empty: the analytic planar arm of Scenario::robot
  std::string base_link, tip_link;
  std::vector<double> tool_offset_m{0.0, 0.0, 0.0};              ///< tool point in tip_link's frame [m]
  JointCoordinates coordinates = JointCoordinates::relative;     ///< absolute: planar chains only
  std::vector<double> gravity_m_per_s2{0.0, 0.0, -9.81};         ///< in base_link's frame [m/s^2]
  std::string fnv1a;                                             ///< fnv1a_hex of the URDF text
  std::optional<KdlChain> chain;                                 ///< loaded while parsing (set iff path is)
};

struct Scenario {
  std::string name = "paper";   ///< used for the default output folder results/<name>/
  std::string source = "<embedded paper.yaml>";  ///< where it was read from (for messages)
  ArmParameters robot;          ///< the analytic planar arm (unused when urdf.path is set)
  UrdfRobot urdf;
  GuideParameters environment;
  /// environment.faces: planes of a spatial face chain (a robot whose tool
  /// moves in 3-D); empty: the planar guide of environment.vertices_m.
  std::vector<FacePlane> faces;
  ReferenceParameters reference;
  ControllerParameters controller;
  SensorParameters sensors;
  std::optional<std::vector<double>> initial_q_rad;   ///< default qd(0)
  std::vector<double> initial_dq_rad_per_s;           ///< default zeros
  int initial_sigma = 1;                              ///< 1-based segment
  SimulationOptions simulation;
  MetricsOptions metrics;
  std::vector<std::pair<std::string, std::string>> overridden_fields;  ///< (key, label) of overrides, for error messages
  /// Number of constraint faces (segments of the planar guide, or environment.faces).
  int face_count() const { return faces.empty() ? static_cast<int>(environment.vertices_m.size()) - 1 : static_cast<int>(faces.size()); }
  /// Number of joints n (of the URDF chain, or of the planar arm).
  int joints() const { return urdf.chain ? urdf.chain->dof() : static_cast<int>(robot.link_lengths_m.size()); }
};

/// The scenario's robot: the URDF chain if robot.urdf is set, else the planar arm.
RobotModel robot_model(const Scenario& sc);

/// The YAML text of data/scenarios/paper.yaml, embedded at build time.
const char* embedded_paper_scenario_yaml();
/// The YAML text of data/scenarios/NAME.yaml for NAME in {paper, paper-encoder,
/// paper-smoothed}, embedded at build time; nullptr for any other name.
const char* embedded_scenario_yaml(const std::string& name);

/// Parse a scenario from YAML text. `source` names it in error messages;
/// `overrides` are "dotted.key=value" strings (value in YAML syntax) applied
/// before validation. @throws InputError.
Scenario parse_scenario(const std::string& yaml_text, const std::string& source,
                        const std::vector<std::string>& overrides = {});
/// Overrides that share one source label in error messages (e.g. a gains file).
struct OverrideGroup {
  std::vector<std::string> overrides;  ///< "dotted.key=value"
  std::string label = "--set";
};
/// As above with several groups applied in order (later groups win).
Scenario parse_scenario(const std::string& yaml_text, const std::string& source, const std::vector<OverrideGroup>& groups);
/// Read a scenario file (or the embedded default if `path` is empty) with override groups.
Scenario load_scenario(const std::string& path, const std::vector<OverrideGroup>& groups);

/// Read and parse a scenario file. @throws InputError (also if unreadable).
Scenario load_scenario_file(const std::string& path, const std::vector<std::string>& overrides = {});
/// The embedded paper scenario with overrides.
Scenario load_default_scenario(const std::vector<std::string>& overrides = {});

/// Where a field's value came from: the label of the override that set it
/// ("--set", a gains file) or the scenario's source. For error messages.
std::string source_of(const Scenario& sc, const std::string& field);
/// An InputError message "field: value: rule" prefixed with the field's source.
std::string with_source(const Scenario& sc, const std::string& message);

/// Build the immutable system from a scenario. @throws InputError naming the
/// scenario source and field (reach, singularity, ranges).
SystemModel build_system(const Scenario& sc);
/// The scenario's constraint faces for `robot`: the planar guide of
/// environment.vertices_m (a robot whose tool moves in the x-y plane), or the
/// spatial chain of environment.faces, each face's valid side taken from a
/// reference leg on it. @throws InputError (a face no leg touches, a leg on no
/// face, faces and robot of different dimensions).
FaceChain face_chain(const Scenario& sc, const RobotModel& robot);
InitialState initial_state(const Scenario& sc);

/// The scenario with every default filled in, as YAML text (to_yaml of
/// scenario_yaml.hpp, emitted): what a tuned_scenario file holds.
std::string scenario_yaml(const Scenario& sc);
/// 64-bit FNV-1a of `text`, as 16 hex digits (a content hash, not a secure one).
std::string fnv1a_hex(std::string_view text);
/// fnv1a_hex of the scenario's YAML (YAML::Dump of to_yaml, scenario_yaml.hpp): the hash the
/// tuner's files and resume key name a scenario by.
std::string scenario_hash(const Scenario& sc);
/// One scenario field as documented: docs/scenario.md's tables are generated
/// from the same table that drives parsing, the unknown-field check (with its
/// did-you-mean) and to_yaml (src/io/scenario.cpp).
struct ScenarioFieldDoc {
  std::string section, key;  ///< key is empty for a top-level scalar (`name`)
  std::string type, unit;
  std::string default_value;  ///< markdown; rendered from the built-in defaults unless given
  std::string valid_range, meaning;  ///< markdown
};
/// Every scenario field, in file order.
const std::vector<ScenarioFieldDoc>& scenario_fields();
/// Section names, in file order.
std::vector<std::string> scenario_sections();
/// The markdown table of one section's fields, as in docs/scenario.md. @throws InputError for an unknown section.
std::string scenario_fields_markdown(const std::string& section);

/// `doc` with the text between every pair of markers
///   <!-- BEGIN scenario_fields SECTION ... -->  ...  <!-- END scenario_fields SECTION -->
/// replaced by scenario_fields_markdown(SECTION). @throws InputError when a
/// section has no marker pair or a marker names an unknown section.
std::string splice_scenario_field_tables(const std::string& doc);


/// Deepest nesting of lists and maps in an input file (a scenario needs 4).
inline constexpr int kMaxYamlDepth = 64;
/// Most lists, maps and values in an input file, each alias (*name) counted
/// with everything it repeats (so a few aliases cannot expand exponentially).
inline constexpr std::size_t kMaxYamlNodes = 100'000;

}  // namespace switchtune
