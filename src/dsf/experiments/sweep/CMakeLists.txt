# Sweeps (sweep.h): grid expansion, child processes, MPI ranks when MPI was
# found (only sweep_run.cc includes it), summary.csv.
dsf_library(dsf_sweep SOURCES sweep.cc sweep_run.cc
  DEPS dsf_experiments tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
if(MPI_C_FOUND)
  target_link_libraries(dsf_sweep PRIVATE MPI::MPI_C)
  target_compile_definitions(dsf_sweep PRIVATE DSF_HAVE_MPI)
endif()
dsf_test(dsf_sweep_test SOURCES sweep_test.cc DEPS dsf_sweep)
