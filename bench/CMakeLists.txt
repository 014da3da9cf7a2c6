add_executable(bench_simulate bench_simulate.cpp)
target_compile_options(bench_simulate PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(bench_simulate PRIVATE SWITCHTUNE_SIMULATE_EXE="$<TARGET_FILE:simulate>")
target_link_libraries(bench_simulate PRIVATE switchtune_io benchmark::benchmark Threads::Threads)
add_dependencies(bench_simulate simulate)

# Runs a program and reports its own peak RSS (the whole-program benchmarks; see child_rusage.cpp).
add_executable(child_rusage child_rusage.cpp)
target_compile_options(child_rusage PRIVATE -Wall -Wextra -Wpedantic)

add_executable(bench_verifier bench_verifier.cpp)
target_compile_options(bench_verifier PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(bench_verifier PRIVATE switchtune::verification benchmark::benchmark)

add_executable(bench_evaluate bench_evaluate.cpp)
target_compile_options(bench_evaluate PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(bench_evaluate PRIVATE switchtune_io benchmark::benchmark Threads::Threads)

add_executable(bench_tuner bench_tuner.cpp)
target_compile_options(bench_tuner PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(bench_tuner PRIVATE SWITCHTUNE_TUNER_EXE="$<TARGET_FILE:tuner>"
  SWITCHTUNE_SIMULATE_EXE="$<TARGET_FILE:simulate>" SWITCHTUNE_CHILD_RUSAGE_EXE="$<TARGET_FILE:child_rusage>")
target_link_libraries(bench_tuner PRIVATE switchtune::tuning switchtune_io nlohmann_json::nlohmann_json benchmark::benchmark Threads::Threads)
add_dependencies(bench_tuner tuner simulate child_rusage)

# How well `tuner --paper-study` finds the Pareto front: hypervolume against a dense ground truth and random search.
add_executable(bench_front bench_front.cpp)
target_compile_options(bench_front PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(bench_front PRIVATE SWITCHTUNE_TUNER_EXE="$<TARGET_FILE:tuner>")
target_link_libraries(bench_front PRIVATE switchtune::tuning switchtune_io nlohmann_json::nlohmann_json benchmark::benchmark Threads::Threads)
add_dependencies(bench_front tuner)

# Per-call costs of the URDF robots (UR5e, Panda via KdlChain) and the paper-urdf cycle (docs/performance.md, "URDF robots (KDL)").
add_executable(bench_robot bench_robot.cpp)
target_compile_options(bench_robot PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(bench_robot PRIVATE SWITCHTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_robot PRIVATE switchtune_io benchmark::benchmark Threads::Threads)
