dsf_library(dsf_agents
  SOURCES exact_learner.cc learners.cc tabular_dsf.cc tabular_sf.cc
  DEPS dsf_core dsf_envs_tabular dsf_risk dsf_distributional)
