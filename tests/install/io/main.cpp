// switchtune::io: the installed paper scenario (switchtune_SCENARIO_DIR) read
// and evaluated at gamma 5/10/20.
#include <cstdio>

#include "switchtune/core/evaluation.hpp"
#include "switchtune/io/scenario.hpp"

int main() {
  using namespace switchtune;
  const Scenario sc = load_scenario_file(SWITCHTUNE_SCENARIO_DIR "/paper.yaml");
  const Evaluator ev(build_system(sc), sc.simulation, initial_state(sc), sc.metrics);
  for (double gamma : {5.0, 10.0, 20.0}) {
    Gains g = Gains::of(sc.controller);
    g.gamma = gamma;
    const Evaluation e = ev.evaluate(g);
    if (!e.ok()) return std::fprintf(stderr, "gamma %g: %s\n", gamma, e.message.c_str()), 1;
    std::printf("gamma %g e_rms_settled %.9g %.9g switches %d\n", gamma, e.metrics.e_rms_settled[0],
                e.metrics.e_rms_settled[1], e.metrics.switch_count);
  }
}
