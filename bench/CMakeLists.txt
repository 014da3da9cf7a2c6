add_executable(bench_simulate bench_simulate.cpp)
target_compile_options(bench_simulate PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(bench_simulate PRIVATE switchtune::core benchmark::benchmark)
