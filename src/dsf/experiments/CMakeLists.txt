# Config files (TOML) need only core: dsf_config_io is kept apart so that its
# tests build without the layers below. dsf_experiments is the run loop and
# its outputs; it is the only layer that touches files (docs/design.md §3).
dsf_library(dsf_config_io
  SOURCES config_io.cc config_override.cc config_write.cc field_text.cc
          text_table.cc
  DEPS dsf_core tomlplusplus::tomlplusplus)
dsf_library(dsf_experiments
  SOURCES checkpoint.cc outer_eval.cc outer_run.cc outputs.cc plot_launcher.cc
          rollout.cc run.cc run_config.cc run_lock.cc run_parts.cc task_loop.cc
          transfer.cc transfer_report.cc
  DEPS dsf_config_io dsf_algorithms dsf_envs tomlplusplus::tomlplusplus
       nlohmann_json::nlohmann_json)
# `dsf plot` runs tools/dsf_plot.py of this source tree (plot_launcher.cc).
target_compile_definitions(dsf_experiments PRIVATE
  DSF_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/dsf_plot.py")

dsf_test(dsf_config_io_test SOURCES config_io_test.cc DEPS dsf_config_io)
dsf_test(dsf_experiments_test
  SOURCES checkpoint_test.cc outer_eval_test.cc outer_run_test.cc
          outputs_test.cc rollout_test.cc run_config_test.cc run_test.cc
          transfer_test.cc
  DEPS dsf_experiments
  LEARNING DstSfols.TabularSfRecoversAtLeastNineFrontPoints
           DstRdsfols.TabularDsfRecoversAtLeastNineFrontPoints
           SavedRunTest.TransferActsUnderTheRunsRiskOrTheOneGiven)

# Sweeps (sweep.h): grid expansion, child processes, MPI ranks when MPI was
# found (only sweep_run.cc includes it), summary.csv.
dsf_library(dsf_sweep SOURCES sweep.cc sweep_run.cc
  DEPS dsf_experiments tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
if(MPI_C_FOUND)
  target_link_libraries(dsf_sweep PRIVATE MPI::MPI_C)
  target_compile_definitions(dsf_sweep PRIVATE DSF_HAVE_MPI)
endif()
dsf_test(dsf_sweep_test SOURCES sweep_test.cc DEPS dsf_sweep)
