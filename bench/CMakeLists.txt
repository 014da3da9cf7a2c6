add_executable(bench_simulate bench_simulate.cpp)
target_compile_options(bench_simulate PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(bench_simulate PRIVATE switchtune_io benchmark::benchmark Threads::Threads)

add_executable(bench_verifier bench_verifier.cpp)
target_compile_options(bench_verifier PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(bench_verifier PRIVATE switchtune::verification benchmark::benchmark)

add_executable(bench_evaluate bench_evaluate.cpp)
target_compile_options(bench_evaluate PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(bench_evaluate PRIVATE switchtune_io benchmark::benchmark Threads::Threads)

add_executable(bench_tuner bench_tuner.cpp)
target_compile_options(bench_tuner PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(bench_tuner PRIVATE SWITCHTUNE_TUNER_EXE="$<TARGET_FILE:tuner>")
target_link_libraries(bench_tuner PRIVATE switchtune::tuning switchtune_io nlohmann_json::nlohmann_json benchmark::benchmark Threads::Threads)
add_dependencies(bench_tuner tuner)
