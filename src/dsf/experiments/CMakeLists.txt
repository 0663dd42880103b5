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
# The version for provenance.cc alone, and the git state it includes
# (dsf_git_state.h), written at every build by cmake/git_state.cmake and
# rewritten only when it changes, so that a new commit recompiles one file.
set_source_files_properties(provenance.cc PROPERTIES COMPILE_DEFINITIONS
  "DSF_VERSION=\"${PROJECT_VERSION}\"")
set(dsf_git_state_header ${CMAKE_CURRENT_BINARY_DIR}/generated/dsf_git_state.h)
add_custom_target(dsf_git_state
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DGIT_EXECUTABLE=${GIT_EXECUTABLE} -DOUT=${dsf_git_state_header}
          -P ${PROJECT_SOURCE_DIR}/cmake/git_state.cmake
  BYPRODUCTS ${dsf_git_state_header}
  COMMENT "Reading the git commit for dsf's provenance")
add_dependencies(dsf_experiments dsf_git_state)
target_include_directories(dsf_experiments PRIVATE
  ${CMAKE_CURRENT_BINARY_DIR}/generated)

dsf_test(dsf_experiments_test EACH
  SOURCES checkpoint_test.cc outer_eval_test.cc outer_run_test.cc
          outer_morl_metrics_test.cc outputs_test.cc provenance_test.cc
          rollout_test.cc run_test.cc transfer_test.cc true_front_test.cc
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
