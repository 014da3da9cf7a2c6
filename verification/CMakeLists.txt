# verification: the paper's common Lyapunov function across switches, the
# report, the falsification.
add_library(switchtune_verification lyapunov.cpp verifier.cpp report.cpp falsify.cpp)
add_library(switchtune::verification ALIAS switchtune_verification)
set_target_properties(switchtune_verification PROPERTIES EXPORT_NAME verification)
target_compile_features(switchtune_verification PUBLIC cxx_std_20)
target_compile_options(switchtune_verification PRIVATE -Wall -Wextra -Wpedantic)
target_include_directories(switchtune_verification PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(switchtune_verification PUBLIC switchtune_io PRIVATE NLopt::nlopt_cxx Threads::Threads)

install(TARGETS switchtune_verification EXPORT switchtuneTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/switchtune DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
