# Sweeps (sweep.h): grid expansion, child processes, MPI ranks when MPI was
# found (only sweep_run.cc includes it), summary.csv; the numbers over seeds
# and the paired t intervals (seed_comparison.h).
dsf_library(dsf_sweep SOURCES sweep.cc sweep_run.cc seed_comparison.cc
  DEPS dsf_experiments tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
if(MPI_C_FOUND)
  target_link_libraries(dsf_sweep PRIVATE MPI::MPI_C)
  target_compile_definitions(dsf_sweep PRIVATE DSF_HAVE_MPI)
endif()
dsf_test(dsf_sweep_test SOURCES sweep_test.cc DEPS dsf_sweep)
dsf_test(dsf_seed_comparison_test SOURCES seed_comparison_test.cc DEPS dsf_sweep)
