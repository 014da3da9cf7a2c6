cmake_minimum_required(VERSION 3.25)
project(switchtune VERSION 0.1.0 LANGUAGES CXX)

option(SWITCHTUNE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SWITCHTUNE_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(SWITCHTUNE_FUZZ "Build the libFuzzer targets in fuzz/ (clang; see scripts/fuzz.sh)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# No fused multiply-add contraction: the fixed-size kernels are bit for bit the
# general code and SUNDIALS' own (tests/test_fast_paths.cpp), which holds only
# if neither side contracts a*b+c (GCC would on an FMA target, e.g. -march=native).
add_compile_options(-ffp-contract=off)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

include(GNUInstallDirs)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only Boost.Math (libboost-math-dev): TOMS 748 in the native RK stepper
# Debian ships the C++ API (libnlopt-cxx-dev) with its own config in cmake/nlopt_cxx/.
find_package(NLopt 2.7 REQUIRED CONFIG NAMES nlopt_cxx CONFIGS NLoptConfig.cmake)  # verification/, tuning/
if(NOT TARGET NLopt::nlopt_cxx)
  message(FATAL_ERROR "NLopt C++ API not found (Debian: libnlopt-cxx-dev); NLopt_DIR=${NLopt_DIR}")
endif()
find_package(Ceres 2.1 REQUIRED)   # tuning/ least-squares stage
find_package(Pagmo REQUIRED)       # tuning/ multi-objective stage (pagmo2: NSGA-II, MOEA/D, NSPSO, hypervolume)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
# URDF robots (issue 19): KDL evaluates the chain (core, private), urdfdom reads
# the file (io, private). Not kdl_parser: it pulls in roscpp (design/general-robots.md 2.5).
# Debian's orocos_kdl config defines no target, only orocos_kdl_LIBRARIES (the
# bare name orocos-kdl) and the include dirs: the library is looked up here by
# full path so core's exported link line names a file, not a -l guess.
find_package(orocos_kdl 1.5 REQUIRED CONFIG)
find_library(SWITCHTUNE_KDL_LIBRARY NAMES ${orocos_kdl_LIBRARIES} orocos-kdl
  HINTS ${orocos_kdl_DIR}/../.. ${orocos_kdl_DIR}/../../.. REQUIRED)
find_package(urdfdom REQUIRED CONFIG)  # targets urdfdom::urdfdom_model (+ urdfdom_headers, console_bridge)

# Layers, each a folder with its own include prefix; dependencies point down only:
# core <- io <- verification, tuning <- apps, reproduce.
add_subdirectory(src/core)
add_subdirectory(src/io)
add_subdirectory(verification)
add_subdirectory(tuning)
add_subdirectory(src/apps)
add_subdirectory(reproduce)

if(SWITCHTUNE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  find_package(ZLIB REQUIRED)  # the reproduce tests decode the PNG figures
  add_subdirectory(tests)
endif()
if(SWITCHTUNE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(SWITCHTUNE_FUZZ)
  add_subdirectory(fuzz)
endif()

# --- package config so other projects can find_package(switchtune) ---
# tests/install/ (ctest InstallConsumer) builds a consumer of each target against an install.
include(CMakePackageConfigHelpers)
set(SWITCHTUNE_INSTALL_SCENARIODIR ${CMAKE_INSTALL_DATADIR}/switchtune/scenarios)
configure_package_config_file(cmake/switchtuneConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/switchtuneConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/switchtune
  PATH_VARS SWITCHTUNE_INSTALL_SCENARIODIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/switchtuneConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(EXPORT switchtuneTargets NAMESPACE switchtune::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/switchtune)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/switchtuneConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/switchtuneConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/switchtune)
install(DIRECTORY data/scenarios DESTINATION ${CMAKE_INSTALL_DATADIR}/switchtune)
