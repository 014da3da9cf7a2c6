# A downstream project of switchtune::io alone, built against an installed
# prefix by tests/install/run_consumers.cmake (ctest InstallConsumer).
cmake_minimum_required(VERSION 3.25)
project(switchtune_consumer_io LANGUAGES CXX)
find_package(switchtune 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE switchtune::io)
# The installed scenarios (data/scenarios), from the package config.
target_compile_definitions(consumer PRIVATE SWITCHTUNE_SCENARIO_DIR="${switchtune_SCENARIO_DIR}")
