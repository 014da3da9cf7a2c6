// switchtune::verification: the embedded paper scenario verified on its
// nominal trajectory only (no perturbed draws); its JSON report through the
// explicitly named header report_json.hpp (nlohmann-json found by the package).
#include <cstdio>

#include "switchtune/verification/report_json.hpp"
#include "switchtune/verification/verifier.hpp"

int main() {
  using namespace switchtune;
  const Scenario sc = load_default_scenario();
  VerifierOptions opt;
  opt.trajectories = 0;
  opt.threads = 1;
  const VerificationReport r = verify(sc, opt);
  if (r.trajectories.size() != 1 || r.simulation_failed) return std::fprintf(stderr, "no nominal run\n"), 1;
  if (report_json(sc, r).at("verdict") != std::string(to_string(r.verdict))) return std::fprintf(stderr, "report_json: verdict differs\n"), 1;
  std::printf("verdict %s switches %zu simulations %ld violated", std::string(to_string(r.verdict)).c_str(),
              r.trajectories[0].switches.size(), r.simulations);
  for (const Check c : r.violated_checks) std::printf(" %s", std::string(to_string(c)).c_str());
  std::printf("\n");
}
