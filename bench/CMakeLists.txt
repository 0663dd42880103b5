# Benchmarks (Google Benchmark).
add_executable(tabular_sf_bench tabular_sf_bench.cc)
target_link_libraries(tabular_sf_bench PRIVATE dsf_algorithms dsf_envs
                      benchmark::benchmark benchmark::benchmark_main)
