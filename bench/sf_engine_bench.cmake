# One SF update and SFDQN on Reacher: the native engine against libtorch,
# with their ratio (sf_engine_bench.cc). Its own main, to print the
# comparison.
add_executable(sf_engine_bench sf_engine_bench.cc)
target_include_directories(sf_engine_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(sf_engine_bench PRIVATE dsf_algorithms dsf_envs
                      dsf_agents dsf_nn_native benchmark::benchmark)
dsf_torch_sources(sf_engine_bench sf_engine_bench.cc)

# SFDQN + GPI on FourRoom, native engine, the first 3 OLS iterations:
# steps/s per task against the FLOP bound at the sgemm peak.
add_executable(sf_four_room_bench sf_four_room_bench.cc)
target_include_directories(sf_four_room_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(sf_four_room_bench PRIVATE dsf_algorithms dsf_envs
                      dsf_agents dsf_nn_native benchmark::benchmark)
dsf_torch_sources(sf_four_room_bench sf_four_room_bench.cc)
