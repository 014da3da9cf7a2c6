# core: model, guide, reference, controller, sensors, integrators, simulator,
# metrics, the Lyapunov function, evaluation. No YAML, no JSON, no files (STYLE.md).
add_library(switchtune_core
  types.cpp arm.cpp robot_model.cpp guide.cpp reference.cpp controller.cpp sensors.cpp dynamics.cpp
  integrator.cpp rk_integrator.cpp large_block.cpp simulator.cpp metrics.cpp gains.cpp evaluation.cpp model_check.cpp
  lyapunov_function.cpp workers.cpp kdl_chain.cpp)
add_library(switchtune::core ALIAS switchtune_core)
set_target_properties(switchtune_core PROPERTIES EXPORT_NAME core OUTPUT_NAME switchtune_core)
target_compile_features(switchtune_core PUBLIC cxx_std_20)
target_compile_options(switchtune_core PRIVATE -Wall -Wextra -Wpedantic)
target_include_directories(switchtune_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# nvector_kernels.hpp (SUNDIALS types) stays private to core; the tests reach it
# through their own include path.
# KDL (kdl_chain.cpp) is private too: kdl_chain.hpp hides it behind a pointer.
# Its library is named by full path (CMakeLists.txt), so the exported link
# line needs no find_dependency for it.
target_include_directories(switchtune_core SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(switchtune_core
  PUBLIC Eigen3::Eigen
  PRIVATE Boost::headers SUNDIALS::cvode_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared ${SWITCHTUNE_KDL_LIBRARY})

install(TARGETS switchtune_core EXPORT switchtuneTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/switchtune DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
