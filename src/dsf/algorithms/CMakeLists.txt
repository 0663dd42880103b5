dsf_library(dsf_algorithms
  SOURCES corner_weights.cc evaluate.cc gpi.cc ols.cc train_task.cc wcpi.cc
  DEPS dsf_agents dsf_cddlib dsf_glpk)
dsf_test(dsf_algorithms_test
  SOURCES corner_weights_test.cc evaluate_test.cc gpi_test.cc ols_test.cc
          train_task_test.cc wcpi_test.cc
  DEPS dsf_algorithms dsf_envs)
# Its own binary: it replaces the global operator new to count allocations.
dsf_test(dsf_hot_path_allocation_test
  SOURCES hot_path_allocation_test.cc
  DEPS dsf_algorithms dsf_envs)
