# The experiment layer, the only one that touches files (docs/design.md §3):
# config/ (TOML in and out, the run schema), the runs themselves (run,
# outer_run and their parts), their persistence (outputs, checkpoint,
# run_lock), and sweep/ (grids of runs).
add_subdirectory(config)

dsf_library(dsf_experiments
  SOURCES checkpoint.cc console.cc outer_eval.cc outer_run.cc outputs.cc
          plot_launcher.cc provenance.cc rollout.cc run.cc run_lock.cc
          run_setup.cc task_loop.cc transfer.cc transfer_report.cc
          true_front.cc
  DEPS dsf_run_config dsf_algorithms dsf_envs tomlplusplus::tomlplusplus
       nlohmann_json::nlohmann_json)
# `dsf plot` runs tools/dsf_plot.py of this source tree (plot_launcher.cc).
target_compile_definitions(dsf_experiments PRIVATE
  DSF_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/dsf_plot.py")
# The version and git state (root CMakeLists.txt) for provenance.cc alone,
# so that a new commit recompiles one file.
set_source_files_properties(provenance.cc PROPERTIES COMPILE_DEFINITIONS
  "DSF_VERSION=\"${PROJECT_VERSION}\";DSF_GIT_COMMIT=\"${DSF_GIT_COMMIT}\";DSF_GIT_DIRTY=${DSF_GIT_DIRTY}")

dsf_test(dsf_experiments_test
  SOURCES checkpoint_test.cc outer_eval_test.cc outer_run_test.cc
          outer_morl_metrics_test.cc outputs_test.cc provenance_test.cc
          rollout_test.cc run_test.cc transfer_test.cc
  DEPS dsf_experiments
  LEARNING DstSfols.TabularSfRecoversAtLeastNineFrontPoints
           DstRdsfols.TabularDsfRecoversAtLeastNineFrontPoints
           SavedRunTest.TransferActsUnderTheRunsRiskOrTheOneGiven)
if(TARGET dsf_experiments_test)
  # the version provenance_test.cc expects in summary.json
  target_compile_definitions(dsf_experiments_test PRIVATE
                             DSF_TEST_VERSION="${PROJECT_VERSION}")
endif()

add_subdirectory(sweep)
