dsf_library(dsf_algorithms
  SOURCES evaluate.cc gpi.cc train_task.cc
  DEPS dsf_agents)
dsf_test(dsf_algorithms_test
  SOURCES evaluate_test.cc gpi_test.cc train_task_test.cc
  DEPS dsf_algorithms dsf_envs)
# Its own binary: it replaces the global operator new to count allocations.
dsf_test(dsf_hot_path_allocation_test
  SOURCES hot_path_allocation_test.cc
  DEPS dsf_algorithms dsf_envs)
