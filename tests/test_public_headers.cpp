// The public headers hold no YAML or JSON library (issue 23, item 3): a
// translation unit that includes every plain public header of core, io,
// verification and tuning must see neither yaml-cpp nor nlohmann-json. The
// functions on their types live in explicitly named headers that only the
// files that need them include: io/scenario_yaml.hpp, io/json.hpp,
// verification/report_json.hpp. Fails to compile if one comes back.
#include "switchtune/core/arm.hpp"
#include "switchtune/core/controller.hpp"
#include "switchtune/core/dynamics.hpp"
#include "switchtune/core/evaluation.hpp"
#include "switchtune/core/gains.hpp"
#include "switchtune/core/guide.hpp"
#include "switchtune/core/integrator.hpp"
#include "switchtune/core/large_block.hpp"
#include "switchtune/core/metrics.hpp"
#include "switchtune/core/model_check.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/sensors.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/core/trace.hpp"
#include "switchtune/core/types.hpp"
#include "switchtune/core/workers.hpp"
#include "switchtune/io/csv.hpp"
#include "switchtune/io/gains_file.hpp"
#include "switchtune/io/initial_condition.hpp"
#include "switchtune/io/number_format.hpp"
#include "switchtune/io/output.hpp"
#include "switchtune/io/plot.hpp"
#include "switchtune/io/results_folder.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/io/termination.hpp"
#include "switchtune/io/trace_csv.hpp"
#include "switchtune/verification/falsify.hpp"
#include "switchtune/verification/lyapunov.hpp"
#include "switchtune/verification/verifier.hpp"

// NLOHMANN_JSON_VERSION_MAJOR: every nlohmann header (json.hpp, json_fwd.hpp)
// defines it (detail/abi_macros.hpp); YAML_CPP_API: every yaml-cpp header
// includes yaml-cpp/dll.h, which defines it.
#if defined(NLOHMANN_JSON_VERSION_MAJOR) || defined(INCLUDE_NLOHMANN_JSON_HPP_)
#error "a plain public header includes nlohmann-json: move the function into a *_json.hpp / json.hpp header"
#endif
#if defined(YAML_CPP_API) || defined(YAML_H_62B23520_7C8E_11DE_8A39_0800200C9A66)
#error "a plain public header includes yaml-cpp: move the function into scenario_yaml.hpp"
#endif

#include <gtest/gtest.h>

// The check is the compilation above; this test names it in the test list.
TEST(PublicHeaderTest, PlainHeadersIncludeNoYamlOrJson) { SUCCEED(); }
