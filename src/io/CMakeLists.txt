# io: scenario files <-> Scenario, result files written atomically.
# Embed the default scenarios so the programs run with no file.
set(SWITCHTUNE_EMBED_SRC ${CMAKE_CURRENT_BINARY_DIR}/embedded_scenarios.cpp)
file(READ ${PROJECT_SOURCE_DIR}/data/scenarios/paper.yaml SWITCHTUNE_PAPER_YAML)
file(READ ${PROJECT_SOURCE_DIR}/data/scenarios/paper-encoder.yaml SWITCHTUNE_PAPER_ENCODER_YAML)
file(READ ${PROJECT_SOURCE_DIR}/data/scenarios/paper-smoothed.yaml SWITCHTUNE_PAPER_SMOOTHED_YAML)
configure_file(embedded_scenarios.cpp.in ${SWITCHTUNE_EMBED_SRC} @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/scenarios/paper.yaml
  ${PROJECT_SOURCE_DIR}/data/scenarios/paper-encoder.yaml ${PROJECT_SOURCE_DIR}/data/scenarios/paper-smoothed.yaml)
add_library(switchtune_io scenario.cpp input_file.cpp initial_condition.cpp gains_file.cpp evaluator_factory.cpp
  number_format.cpp csv.cpp trace_csv.cpp summary_json.cpp termination.cpp results_folder.cpp plot.cpp urdf.cpp
  ${SWITCHTUNE_EMBED_SRC})
add_library(switchtune::io ALIAS switchtune_io)
set_target_properties(switchtune_io PROPERTIES EXPORT_NAME io OUTPUT_NAME switchtune_io)
target_compile_options(switchtune_io PRIVATE -Wall -Wextra -Wpedantic)
target_include_directories(switchtune_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# urdfdom (urdf.cpp) is private: urdf.hpp returns core's ChainDescription.
target_link_libraries(switchtune_io PUBLIC switchtune_core yaml-cpp nlohmann_json::nlohmann_json PRIVATE Threads::Threads urdfdom::urdfdom_model)

install(TARGETS switchtune_io EXPORT switchtuneTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/switchtune DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
