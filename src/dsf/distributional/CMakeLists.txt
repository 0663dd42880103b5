dsf_library(dsf_distributional
  SOURCES fractions.cc quantile_loss.cc distance.cc
  DEPS dsf_core)
dsf_test(dsf_distributional_test
  SOURCES fractions_test.cc quantile_loss_test.cc distance_test.cc
  DEPS dsf_distributional)
