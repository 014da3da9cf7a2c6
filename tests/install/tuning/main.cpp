// switchtune::tuning: the default search space, and the Pareto front, knee
// and (pagmo) hypervolume of four fixed (track, chatter) points.
#include <cstdio>

#include "switchtune/tuning/moea.hpp"
#include "switchtune/tuning/parameter_space.hpp"
#include "switchtune/tuning/pareto.hpp"

int main() {
  using namespace switchtune;
  const ParameterSpace space = ParameterSpace::standard(Gains{}, false);
  const Gains mid = space.to_gains(space.from_unit(std::vector<double>(space.dimension(), 0.5)));
  std::printf("space %d mid gamma %.6g\n", space.dimension(), mid.gamma);
  const std::vector<tuning::Point2> pts{{1, 4}, {2, 2}, {3, 3}, {4, 1}};
  const std::vector<std::size_t> front = tuning::pareto_front(pts);
  std::printf("front");
  for (std::size_t i : front) std::printf(" %zu", i);
  std::printf(" knee %zu hypervolume %.4f\n", tuning::knee(pts, front), tuning::hypervolume_log10(pts).value);
}
