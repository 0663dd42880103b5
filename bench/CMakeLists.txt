# Benchmarks (Google Benchmark).
add_executable(tabular_sf_bench tabular_sf_bench.cc)
target_link_libraries(tabular_sf_bench PRIVATE dsf_algorithms dsf_envs
                      benchmark::benchmark benchmark::benchmark_main)

# MuJoCo environments next to raw mj_step of the same models.
add_executable(env_bench env_bench.cc)
target_link_libraries(env_bench PRIVATE dsf_envs benchmark::benchmark
                      benchmark::benchmark_main)
