// switchtune::core alone: the paper's arm, guide, reference and controller
// from the core's defaults (which are the paper's), evaluated at gamma 5/10/20.
#include <cstdio>

#include "switchtune/core/evaluation.hpp"

int main() {
  using namespace switchtune;
  const PlanarArm arm{ArmParameters{}};
  SystemModel sys{arm, Guide(GuideParameters{}), Reference(ReferenceParameters{}, arm),
                  ControlLaw(ControllerParameters{}, arm), SensorModel(SensorParameters{})};
  const Evaluator ev(sys, SimulationOptions{}, InitialState{}, MetricsOptions{});
  for (double gamma : {5.0, 10.0, 20.0}) {
    Gains g;
    g.gamma = gamma;
    const Evaluation e = ev.evaluate(g);
    if (!e.ok()) return std::fprintf(stderr, "gamma %g: %s\n", gamma, e.message.c_str()), 1;
    std::printf("gamma %g e_rms_settled %.9g %.9g switches %d\n", gamma, e.metrics.e_rms_settled[0],
                e.metrics.e_rms_settled[1], e.metrics.switch_count);
  }
}
