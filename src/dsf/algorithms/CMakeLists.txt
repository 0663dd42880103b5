dsf_library(dsf_algorithms
  SOURCES batched_gpi.cc corner_weights.cc evaluate.cc gpi.cc morl_metrics.cc
          ols.cc train_task.cc wcpi.cc
  DEPS dsf_agents dsf_nn dsf_cddlib dsf_glpk)
dsf_torch_sources(dsf_algorithms batched_gpi.cc gpi.cc)
dsf_test(dsf_algorithms_test
  SOURCES corner_weights_test.cc evaluate_test.cc gpi_test.cc
          morl_metrics_test.cc ols_test.cc train_task_test.cc wcpi_test.cc
  DEPS dsf_algorithms dsf_envs
  LEARNING TrainTask.TabularSfReachesTheOptimalValueOnARandomMdp)
# Batched (D)GPI over network libraries (libtorch): its own binary.
dsf_test(dsf_batched_gpi_test
  SOURCES batched_gpi_test.cc
  DEPS dsf_algorithms)
dsf_torch_sources(dsf_batched_gpi_test batched_gpi_test.cc)
# Its own binary: it replaces the global operator new to count allocations.
dsf_test(dsf_hot_path_allocation_test
  SOURCES hot_path_allocation_test.cc
  DEPS dsf_algorithms dsf_envs)
dsf_torch_sources(dsf_hot_path_allocation_test hot_path_allocation_test.cc)
# Acting during training: IQN at fresh fractions, the rest as before
# (libtorch).
dsf_test(dsf_train_task_acting_test
  SOURCES train_task_acting_test.cc
  DEPS dsf_algorithms dsf_envs)
dsf_torch_sources(dsf_train_task_acting_test train_task_acting_test.cc)
