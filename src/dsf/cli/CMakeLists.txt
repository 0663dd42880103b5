# The `dsf` binary, placed at <build>/dsf so that `build/dsf` works.
add_executable(dsf main.cc commands.cc exit_status.cc)
target_link_libraries(dsf PRIVATE dsf_experiments CLI11::CLI11)
set_target_properties(dsf PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# dsf_binary_test(NAME SOURCES ... DEPS ...): a test of the real `dsf`
# binary (its path in DSF_BINARY, built first; binary_test.h).
function(dsf_binary_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  dsf_test(${name} EACH SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS})
  if(TARGET ${name})
    target_compile_definitions(${name} PRIVATE DSF_BINARY="$<TARGET_FILE:dsf>")
    add_dependencies(${name} dsf)
  endif()
endfunction()

# Runs the real binary: exit codes and messages for bad input, and a smoke
# run of the main job with a tiny budget.
dsf_binary_test(dsf_cli_test SOURCES cli_test.cc DEPS dsf_experiments)

# `dsf sweep` through the real binary: a tabular sweep run, re-run, killed
# and resumed, with and without mpirun (the MPI test skips only in a build
# without MPI).
target_link_libraries(dsf PRIVATE dsf_sweep)
dsf_binary_test(dsf_sweep_cli_test SOURCES sweep_cli_test.cc DEPS dsf_sweep)
if(TARGET dsf_sweep_cli_test AND MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
  target_compile_definitions(dsf_sweep_cli_test PRIVATE
                             DSF_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()

# `dsf transfer`, `dsf eval` and `dsf plot` through the real binary
# (plot_cli_test.cc).
dsf_binary_test(dsf_plot_cli_test SOURCES plot_cli_test.cc DEPS dsf_experiments)

# Hostile input through the real binary: one case per kind of
# bad input or fault, each refused with exit code 2 and a message that
# names the problem, leaving the files of two finished runs unchanged.
# One ctest test for the whole binary, not one per case as dsf_test
# registers them: the cases share runs trained once per process
# (SetUpTestSuite), and a process per case would train them ~65 times.
if(DSF_BUILD_TESTS)
  add_executable(dsf_hostile_input_test hostile_input_test.cc)
  target_link_libraries(dsf_hostile_input_test PRIVATE dsf_experiments
                        GTest::gtest GTest::gtest_main)
  target_compile_definitions(dsf_hostile_input_test PRIVATE
                             DSF_BINARY="$<TARGET_FILE:dsf>")
  add_dependencies(dsf_hostile_input_test dsf)
  add_test(NAME dsf_hostile_input_test COMMAND dsf_hostile_input_test)
  # COST: its ~70 dsf processes take about 90 s on a 2-core Xeon, one of the
  # longest tests, and it is registered last; ctest -j starts tests of
  # higher cost first when it has no timings of its own yet (a fresh build
  # directory, as in CI), so it runs beside the others instead of alone at
  # the end. TIMEOUT: at a load average of 6 on a 2-core AMD EPYC each
  # process took 4-6 s and the whole test passed 300 s.
  set_tests_properties(dsf_hostile_input_test PROPERTIES TIMEOUT 900 COST 90
    ENVIRONMENT
    "DSF_SOURCE_DIR=${PROJECT_SOURCE_DIR};OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")
endif()

# The reliability guarantees through the real binary (README): locks,
# resuming a finished run, verified checkpoints, the memory limit, config
# files that are not regular or too large, command-line words.
dsf_binary_test(dsf_reliability_test SOURCES reliability_test.cc
                DEPS dsf_experiments)
