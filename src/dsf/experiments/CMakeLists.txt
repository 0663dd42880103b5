# The experiment layer, the only one that touches files (docs/design.md §3):
# config/ (TOML in and out, the run schema), the runs themselves (run,
# outer_run and their parts), their persistence (outputs, checkpoint,
# run_lock), and sweep/ (grids of runs).
add_subdirectory(config)

dsf_library(dsf_experiments
  SOURCES checkpoint.cc console.cc outer_eval.cc outer_run.cc outputs.cc
          plot_launcher.cc rollout.cc run.cc run_lock.cc run_setup.cc
          task_loop.cc transfer.cc transfer_report.cc
  DEPS dsf_run_config dsf_algorithms dsf_envs tomlplusplus::tomlplusplus
       nlohmann_json::nlohmann_json)
# `dsf plot` runs tools/dsf_plot.py of this source tree (plot_launcher.cc).
target_compile_definitions(dsf_experiments PRIVATE
  DSF_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/dsf_plot.py")

dsf_test(dsf_experiments_test
  SOURCES checkpoint_test.cc outer_eval_test.cc outer_run_test.cc
          outputs_test.cc rollout_test.cc run_test.cc transfer_test.cc
  DEPS dsf_experiments
  LEARNING DstSfols.TabularSfRecoversAtLeastNineFrontPoints
           DstRdsfols.TabularDsfRecoversAtLeastNineFrontPoints
           SavedRunTest.TransferActsUnderTheRunsRiskOrTheOneGiven)

add_subdirectory(sweep)
