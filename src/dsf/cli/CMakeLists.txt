# The `dsf` binary, placed at <build>/dsf so that `build/dsf` works.
add_executable(dsf main.cc)
target_link_libraries(dsf PRIVATE dsf_experiments CLI11::CLI11)
set_target_properties(dsf PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Runs the real binary: exit codes and messages for bad input, and a smoke
# run of the main job with a tiny budget.
dsf_test(dsf_cli_test SOURCES cli_test.cc DEPS dsf_experiments)
if(TARGET dsf_cli_test)
  target_compile_definitions(dsf_cli_test PRIVATE DSF_BINARY="$<TARGET_FILE:dsf>")
  add_dependencies(dsf_cli_test dsf)
endif()

# `dsf sweep` through the real binary: a tabular sweep run, re-run, killed
# and resumed, with and without mpirun (the MPI test skips only in a build
# without MPI).
target_link_libraries(dsf PRIVATE dsf_sweep)
dsf_test(dsf_sweep_cli_test SOURCES sweep_cli_test.cc DEPS dsf_sweep)
if(TARGET dsf_sweep_cli_test)
  target_compile_definitions(dsf_sweep_cli_test PRIVATE
                             DSF_BINARY="$<TARGET_FILE:dsf>")
  if(MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
    target_compile_definitions(dsf_sweep_cli_test PRIVATE
                               DSF_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  endif()
  add_dependencies(dsf_sweep_cli_test dsf)
endif()

# `dsf plot` runs tools/dsf_plot.py of this source tree; `dsf transfer`,
# `dsf eval` and `dsf plot` through the real binary (plot_cli_test.cc).
target_compile_definitions(dsf PRIVATE
                           DSF_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/dsf_plot.py")
dsf_test(dsf_plot_cli_test SOURCES plot_cli_test.cc DEPS dsf_experiments)
if(TARGET dsf_plot_cli_test)
  target_compile_definitions(dsf_plot_cli_test PRIVATE
                             DSF_BINARY="$<TARGET_FILE:dsf>")
  add_dependencies(dsf_plot_cli_test dsf)
endif()

# The reliability guarantees through the real binary (README): locks,
# resuming a finished run, verified checkpoints, the memory limit, config
# files that are not regular or too large, command-line words.
dsf_test(dsf_reliability_test SOURCES reliability_test.cc DEPS dsf_experiments)
if(TARGET dsf_reliability_test)
  target_compile_definitions(dsf_reliability_test PRIVATE
                             DSF_BINARY="$<TARGET_FILE:dsf>")
  add_dependencies(dsf_reliability_test dsf)
endif()
