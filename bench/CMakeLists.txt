# Benchmarks (Google Benchmark).
add_executable(tabular_sf_bench tabular_sf_bench.cc)
target_link_libraries(tabular_sf_bench PRIVATE dsf_algorithms dsf_envs
                      benchmark::benchmark benchmark::benchmark_main)

# MuJoCo environments next to raw mj_step of the same models.
add_executable(env_bench env_bench.cc)
target_link_libraries(env_bench PRIVATE dsf_envs benchmark::benchmark
                      benchmark::benchmark_main)

# (D)GPI action selection over network-policy libraries: batched vs separate.
add_executable(dgpi_bench dgpi_bench.cc)
target_include_directories(dgpi_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(dgpi_bench PRIVATE dsf_algorithms benchmark::benchmark
                      benchmark::benchmark_main)
dsf_torch_sources(dgpi_bench dgpi_bench.cc)

# One DSFDQN update per fraction kind at the Reacher defaults.
add_executable(dsf_update_bench dsf_update_bench.cc)
target_include_directories(dsf_update_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(dsf_update_bench PRIVATE dsf_agents dsf_nn
                      benchmark::benchmark benchmark::benchmark_main)
dsf_torch_sources(dsf_update_bench dsf_update_bench.cc)

# SFDQN: one update at the Reacher defaults, and SFDQN + GPI on FourRoom.
add_executable(sfdqn_bench sfdqn_bench.cc)
target_include_directories(sfdqn_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(sfdqn_bench PRIVATE dsf_algorithms dsf_envs dsf_nn
                      benchmark::benchmark benchmark::benchmark_main)
dsf_torch_sources(sfdqn_bench sfdqn_bench.cc)
include(sf_engine_bench.cmake)  # native SF engine against libtorch
# One DSF update: the native engine against libtorch, each fraction kind, at
# the main job's and the paper's sizes, and DSFDQN on Reacher end to end
# (dsf_engine_bench.cc). Its own main.
add_executable(dsf_engine_bench dsf_engine_bench.cc)
target_include_directories(dsf_engine_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(dsf_engine_bench PRIVATE dsf_algorithms dsf_envs
                      dsf_agents dsf_nn benchmark::benchmark)
dsf_torch_sources(dsf_engine_bench dsf_engine_bench.cc)
