#include "switchtune/tuning/robust_set.hpp"
#include "switchtune/io/scenario_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace switchtune::tuning {

RobustSet load_robust_set(const std::string& path, const Scenario& base) {
  RobustSet rs;
  rs.path = path;
  rs.text = read_input_file(path, "scenario-set file");
  YAML::Node root;
  try {
    root = YAML::Load(rs.text);
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": malformed YAML: " + e.msg);
  }
  const std::string where = path + ": ";
  if (!root.IsMap()) throw InputError(where + "expected a map with 'aggregate' and 'members'");
  check_yaml_keys(root, path);
  for (const auto& kv : root) {
    const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : "?";
    if (k != "aggregate" && k != "members") throw InputError(where + k + ": unknown field (a set has 'aggregate' and 'members')");
  }
  if (root["aggregate"]) {
    if (!root["aggregate"].IsScalar()) throw InputError(where + "aggregate: expected mean or worst");
    rs.aggregate = root["aggregate"].Scalar();
    if (rs.aggregate != "mean" && rs.aggregate != "worst")
      throw InputError(where + "aggregate: " + rs.aggregate + ": choose one of mean | worst");
  }
  const YAML::Node ms = root["members"];
  if (!ms || !ms.IsSequence() || ms.size() == 0 || ms.size() > 64)
    throw InputError(where + "members: expected a list of 1 to 64 members");
  for (std::size_t k = 0; k < ms.size(); ++k) {
    const YAML::Node m = ms[k];
    const std::string mw = where + "members[" + std::to_string(k) + "]";
    if (!m.IsMap()) throw InputError(mw + ": expected a map");
    RobustMember mem;
    mem.name = "member" + std::to_string(k);
    std::vector<std::string> sets;
    double mass_scale = 1.0, offset = 0.0;
    for (const auto& kv : m) {
      const std::string f = kv.first.IsScalar() ? kv.first.Scalar() : "?";
      try {
        if (f == "name") mem.name = kv.second.as<std::string>();
        else if (f == "set") sets = kv.second.as<std::vector<std::string>>();
        else if (f == "mass_scale") mass_scale = kv.second.as<double>();
        else if (f == "initial_offset_m") offset = kv.second.as<double>();
        else throw InputError(mw + "." + f + ": unknown field (name, set, mass_scale, initial_offset_m)");
      } catch (const YAML::Exception&) {
        throw InputError(mw + "." + f + ": wrong type");
      }
    }
    if (!(mass_scale > 0.0) || !std::isfinite(mass_scale) || mass_scale > 100.0)
      throw InputError(mw + ".mass_scale: " + std::to_string(mass_scale) + ": must be in (0, 100]");
    if (!std::isfinite(offset) || std::abs(offset) > 10.0)
      throw InputError(mw + ".initial_offset_m: " + std::to_string(offset) + ": must be finite, |offset| <= 10 m");
    Scenario sc = base;
    if (!sets.empty()) {
      // Re-parse the base with the member's overrides (errors name the member).
      YAML::Emitter e;
      e << to_yaml(base);
      sc = parse_scenario(e.c_str(), base.source, std::vector<OverrideGroup>{{sets, mw + ".set"}});
    }
    for (double& x : sc.robot.masses_kg) x *= mass_scale;
    sc.controller.model_mass_scale /= mass_scale;  // the controller keeps its model of the nominal plant
    if (offset != 0.0) {
      const SystemModel sys = build_system(sc);
      InitialCondition ic;
      if (!initial_condition_in_box(sc, sys, offset, 0.0, std::vector<double>(sc.robot.masses_kg.size(), 0.0), ic))
        throw InputError(mw + ".initial_offset_m: " + std::to_string(offset) + ": out of reach");
      ic.bhat0 = sc.controller.bhat0;
      sc = with_initial(sc, ic);
    }
    (void)build_system(sc);  // reach, ranges: fail now, naming the member
    mem.scenario = std::move(sc);
    rs.members.push_back(std::move(mem));
  }
  return rs;
}

Metrics worst_case(const std::vector<Metrics>& runs) {
  Metrics m = combine_phases(runs);
  for (const MetricField& f : kMetricFields) {  // the averaged metrics with a better side: the worst member's
    if (f.combine != MetricCombine::mean || f.better == MetricBetter::neither) continue;
    const bool smallest = f.better == MetricBetter::higher;
    std::vector<double>& out = m.*f.vec;
    out = runs.front().*f.vec;
    for (const Metrics& r : runs)
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = smallest ? std::min(out[i], (r.*f.vec)[i]) : std::max(out[i], (r.*f.vec)[i]);
  }
  return m;
}

EvalFn robust_function(const std::vector<Evaluator>& evs, const std::vector<std::string>& names, const std::string& aggregate,
                       const TunerOptions& opt) {
  const bool trace = opt.objective.require_verified && opt.verdict != nullptr;
  return [&evs, names, aggregate, phases = opt.phases, trace, verdict = opt.verdict](const Gains& g, EvalRecord& r, Residuals* res) {
    std::vector<Metrics> ms;
    const double w = 1.0 / std::sqrt(static_cast<double>(evs.size()));
    for (std::size_t k = 0; k < evs.size(); ++k) {
      EvaluationOptions eo;
      eo.phases = phases;
      eo.integrator = IntegratorKind::fast;
      eo.residuals = res != nullptr;
      eo.keep_trace = trace && k == 0;
      Evaluation e = evs[k].evaluate(g, eo);
      if (!e.ok()) {
        r.status = std::string(to_string(e.status));
        r.reason = "member " + names[k] + ": " + e.message;
        return;
      }
      if (trace && k == 0) verdict(e, g, r);
      if (res) {
        for (double x : e.residuals.tracking) res->tracking.push_back(w * x);
        for (double x : e.residuals.torque_increments) res->torque_increments.push_back(w * x);
      }
      ms.push_back(std::move(e.metrics));
    }
    r.status = "ok";
    r.metrics = aggregate == "worst" ? worst_case(ms) : combine_phases(ms);
    r.metrics.phases = phases;
  };
}

}  // namespace switchtune::tuning
