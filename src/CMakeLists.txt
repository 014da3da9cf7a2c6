# Embed the default scenario in the library so `simulate` runs with no file.
set(SWITCHTUNE_EMBED_SRC ${CMAKE_CURRENT_BINARY_DIR}/embedded_scenarios.cpp)
file(READ ${PROJECT_SOURCE_DIR}/data/scenarios/paper.yaml SWITCHTUNE_PAPER_YAML)
configure_file(embedded_scenarios.cpp.in ${SWITCHTUNE_EMBED_SRC} @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/scenarios/paper.yaml)

add_library(switchtune_core
  types.cpp arm.cpp guide.cpp reference.cpp controller.cpp sensors.cpp dynamics.cpp
  integrator.cpp simulator.cpp metrics.cpp scenario.cpp output.cpp
  model_check.cpp ${SWITCHTUNE_EMBED_SRC})
add_library(switchtune::core ALIAS switchtune_core)
set_target_properties(switchtune_core PROPERTIES EXPORT_NAME core OUTPUT_NAME switchtune_core)
target_compile_features(switchtune_core PUBLIC cxx_std_20)
target_compile_options(switchtune_core PRIVATE -Wall -Wextra -Wpedantic)
target_include_directories(switchtune_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(switchtune_core
  PUBLIC Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared)

add_executable(simulate apps/simulate.cpp)
target_compile_options(simulate PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(simulate PRIVATE switchtune::core CLI11::CLI11)

install(TARGETS switchtune_core simulate EXPORT switchtuneTargets
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/switchtune DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
