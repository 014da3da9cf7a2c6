# A downstream project of switchtune::core alone, built against an installed
# prefix by tests/install/run_consumers.cmake (ctest InstallConsumer).
cmake_minimum_required(VERSION 3.25)
project(switchtune_consumer_core LANGUAGES CXX)
find_package(switchtune 0.1 REQUIRED COMPONENTS core)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE switchtune::core)
