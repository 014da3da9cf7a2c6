# Layers (STYLE.md): core (no YAML, no JSON, no files) -> io (scenario files,
# result files) -> apps. The verifier and the tuner build on core and io.

# --- core: model, guide, reference, controller, sensors, integrators, simulate, metrics, evaluate ---
add_library(switchtune_core
  types.cpp arm.cpp guide.cpp reference.cpp controller.cpp sensors.cpp dynamics.cpp
  integrator.cpp rk_integrator.cpp large_block.cpp simulator.cpp metrics.cpp evaluation.cpp parameter_space.cpp model_check.cpp
  workers.cpp)
add_library(switchtune::core ALIAS switchtune_core)
set_target_properties(switchtune_core PROPERTIES EXPORT_NAME core OUTPUT_NAME switchtune_core)
target_compile_features(switchtune_core PUBLIC cxx_std_20)
target_compile_options(switchtune_core PRIVATE -Wall -Wextra -Wpedantic)
target_include_directories(switchtune_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(switchtune_core
  PUBLIC Eigen3::Eigen
  PRIVATE Boost::headers SUNDIALS::cvode_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared)

# --- io: scenario files <-> Scenario, result files written atomically ---
# Embed the default scenario so `simulate` runs with no file.
set(SWITCHTUNE_EMBED_SRC ${CMAKE_CURRENT_BINARY_DIR}/embedded_scenarios.cpp)
file(READ ${PROJECT_SOURCE_DIR}/data/scenarios/paper.yaml SWITCHTUNE_PAPER_YAML)
file(READ ${PROJECT_SOURCE_DIR}/data/scenarios/paper-encoder.yaml SWITCHTUNE_PAPER_ENCODER_YAML)
file(READ ${PROJECT_SOURCE_DIR}/data/scenarios/paper-smoothed.yaml SWITCHTUNE_PAPER_SMOOTHED_YAML)
configure_file(embedded_scenarios.cpp.in ${SWITCHTUNE_EMBED_SRC} @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/scenarios/paper.yaml
  ${PROJECT_SOURCE_DIR}/data/scenarios/paper-encoder.yaml ${PROJECT_SOURCE_DIR}/data/scenarios/paper-smoothed.yaml)
add_library(switchtune_io scenario.cpp output.cpp ${SWITCHTUNE_EMBED_SRC})
add_library(switchtune::io ALIAS switchtune_io)
set_target_properties(switchtune_io PROPERTIES EXPORT_NAME io OUTPUT_NAME switchtune_io)
target_compile_options(switchtune_io PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(switchtune_io PUBLIC switchtune_core yaml-cpp nlohmann_json::nlohmann_json PRIVATE Threads::Threads)

add_executable(simulate apps/simulate.cpp)
target_compile_options(simulate PRIVATE -Wall -Wextra -Wpedantic)
# V (the trace's Lyapunov column) comes from verification/.
target_link_libraries(simulate PRIVATE switchtune_io switchtune_verification CLI11::CLI11)

install(TARGETS switchtune_core switchtune_io simulate EXPORT switchtuneTargets
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/switchtune DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# Maintainer tool: docs/scenario.md's field tables from the field table (not installed).
add_executable(scenario_docs apps/scenario_docs.cpp)
target_link_libraries(scenario_docs PRIVATE switchtune_io CLI11::CLI11)
