# tuning/: the tuner's search (library) and the `tuner` program.
add_library(switchtune_tuning objective.cpp pareto.cpp record_store.cpp tuner.cpp moea.cpp plots.cpp)
add_library(switchtune::tuning ALIAS switchtune_tuning)
set_target_properties(switchtune_tuning PROPERTIES EXPORT_NAME tuning)
target_compile_features(switchtune_tuning PUBLIC cxx_std_20)
target_compile_options(switchtune_tuning PRIVATE -Wall -Wextra -Wpedantic)
target_include_directories(switchtune_tuning PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(switchtune_tuning PUBLIC switchtune_core PRIVATE NLopt::nlopt_cxx Ceres::ceres Pagmo::pagmo Threads::Threads)

add_executable(tuner apps/tuner.cpp apps/robust_set.cpp)
target_compile_options(tuner PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(tuner PRIVATE SWITCHTUNE_VERSION="${PROJECT_VERSION}")
target_link_libraries(tuner PRIVATE switchtune::tuning switchtune::verification CLI11::CLI11)

install(TARGETS switchtune_tuning tuner EXPORT switchtuneTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/switchtune DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
