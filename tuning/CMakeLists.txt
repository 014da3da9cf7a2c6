# tuning: parameter space, objective, Pareto front, searches, record store,
# robust sets, plots.
add_library(switchtune_tuning parameter_space.cpp objective.cpp pareto.cpp record_store.cpp tuner.cpp moea.cpp plots.cpp
  robust_set.cpp options.cpp report.cpp)
add_library(switchtune::tuning ALIAS switchtune_tuning)
set_target_properties(switchtune_tuning PROPERTIES EXPORT_NAME tuning)
target_compile_features(switchtune_tuning PUBLIC cxx_std_20)
target_compile_options(switchtune_tuning PRIVATE -Wall -Wextra -Wpedantic)
target_include_directories(switchtune_tuning PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(switchtune_tuning PUBLIC switchtune_io PRIVATE NLopt::nlopt_cxx Ceres::ceres Pagmo::pagmo Threads::Threads)

install(TARGETS switchtune_tuning EXPORT switchtuneTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/switchtune DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
