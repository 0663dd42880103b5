dsf_library(dsf_agents
  SOURCES deep_training.cc deep_policy.cc dsfdqn.cc dsfdqn_fractions.cc
          dsfdqn_state.cc exact_learner.cc learners.cc
          policy_io.cc replay_buffer.cc sfdqn.cc tabular_dsf.cc tabular_library.cc tabular_replay.cc
          tabular_sf.cc sfdqn_native.cc dsfdqn_native.cc native_dsf_policy.cc
          deep_train_config.cc dsfdqn_config.cc exact_config.cc sfdqn_config.cc
          tabular_dsf_config.cc tabular_sf_config.cc
  DEPS dsf_core dsf_envs_tabular dsf_risk dsf_distributional dsf_nn
       dsf_nn_native)
dsf_torch_sources(dsf_agents deep_training.cc deep_policy.cc dsfdqn.cc
                  dsfdqn_fractions.cc dsfdqn_state.cc
                  learners.cc policy_io.cc sfdqn.cc sfdqn_native.cc
                  dsfdqn_native.cc native_dsf_policy.cc)
dsf_test(dsf_agents_test
  SOURCES exact_learner_test.cc learners_test.cc policy_io_test.cc
          replay_buffer_test.cc tabular_dsf_test.cc tabular_replay_test.cc
          tabular_sf_test.cc
  DEPS dsf_agents dsf_envs
  LEARNING TabularSfLearner.ConvergesToTheOraclePsiOfItsGreedyPolicy
           TabularDsfLearner.ConvergesToOraclePsiAndMonteCarloDistributions)
dsf_torch_sources(dsf_agents_test policy_io_test.cc)
# Replaces the global operator new, so it runs alone.
dsf_test(dsf_replay_buffer_allocation_test
  SOURCES replay_buffer_allocation_test.cc
  DEPS dsf_agents)
# SFDQN's native engine per step; replaces the global operator new.
dsf_test(dsf_sfdqn_native_allocation_test
  SOURCES sfdqn_native_allocation_test.cc
  DEPS dsf_agents)
dsf_torch_sources(dsf_sfdqn_native_allocation_test
                  sfdqn_native_allocation_test.cc)
# SFDQN (libtorch): its own binary, so its tests build and run apart.
dsf_test(dsf_sfdqn_test
  SOURCES sfdqn_test.cc
  DEPS dsf_agents dsf_envs
  LEARNING SfdqnLearner.LearnsTheOraclePsiOfItsGreedyPolicyOnARandomMdp
           SfdqnNativeLearner.LearnsTheOraclePsiOfItsGreedyPolicyOnARandomMdp)
dsf_torch_sources(dsf_sfdqn_test sfdqn_test.cc)
# DSFDQN (libtorch): its own binary, so its tests build and run apart.
dsf_test(dsf_dsfdqn_test
  SOURCES dsfdqn_test.cc
  DEPS dsf_agents dsf_envs
  LEARNING DsfdqnTest.FixedFractionsLearnOraclePsiAndMonteCarloQuantiles
           DsfdqnTest.SampledFractionsLearnOraclePsiAndMonteCarloQuantiles
           DsfdqnTest.ProposedFractionsLearnOraclePsiAndMonteCarloQuantiles
           DsfdqnTest.ProjectedLossAloneDoesNotTransferToAnOrthogonalTask
           DsfdqnTest.NativeFixedFractionsLearnOraclePsiAndMonteCarloQuantiles
           DsfdqnTest.NativeSampledFractionsLearnOraclePsiAndMonteCarloQuantiles
           DsfdqnTest.NativeProposedFractionsLearnOraclePsiAndMonteCarloQuantiles
           DsfdqnTest.NativeProjectedLossAloneDoesNotTransferToAnOrthogonalTask)
dsf_torch_sources(dsf_dsfdqn_test dsfdqn_test.cc)
# learner.<kind>.device of the deep learners' torch engine (libtorch): the
# CPU is the default bit for bit, the checks' messages, CUDA against the
# CPU where libtorch has a CUDA device (skipped otherwise).
dsf_test(dsf_deep_device_test
  SOURCES deep_device_test.cc
  DEPS dsf_agents)
dsf_torch_sources(dsf_deep_device_test deep_device_test.cc)
# DSFDQN acting fractions (IQN acts at fresh samples; libtorch).
dsf_test(dsf_dsfdqn_acting_test
  SOURCES dsfdqn_acting_test.cc
  DEPS dsf_agents)
dsf_torch_sources(dsf_dsfdqn_acting_test dsfdqn_acting_test.cc)
# DSFDQN's native engine per step; replaces the global operator new.
dsf_test(dsf_dsfdqn_native_allocation_test
  SOURCES dsfdqn_native_allocation_test.cc
  DEPS dsf_agents)
dsf_torch_sources(dsf_dsfdqn_native_allocation_test
                  dsfdqn_native_allocation_test.cc)
