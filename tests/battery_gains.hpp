#pragma once
// The gain sets of the parameter batteries (tests/test_battery.cpp, the fast
// vs accurate battery; tests/test_native_rk.cpp, native vs SUNDIALS ERK): the
// paper's gains and a stiffer and a softer set, as scenario overrides.
#include <string>
#include <vector>

namespace switchtune_test {

struct GainSet {
  const char* name;
  std::vector<std::string> overrides;
};

inline const std::vector<GainSet>& gain_sets() {
  static const std::vector<GainSet> g{
      {"paper", {}},
      {"stiff", {"controller.gamma=25", "controller.epsilon=0.005", "controller.kd=15", "controller.mb=[0.5,0.5]"}},
      {"soft", {"controller.gamma=5", "controller.epsilon=0.05", "controller.kd=60", "controller.eta=5", "controller.mb=[1,1]"}},
  };
  return g;
}

}  // namespace switchtune_test
