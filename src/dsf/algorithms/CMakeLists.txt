dsf_library(dsf_algorithms
  SOURCES evaluate.cc gpi.cc train_task.cc
  DEPS dsf_agents)
