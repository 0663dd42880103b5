dsf_library(dsf_risk
  SOURCES normal.cc risk_operator.cc bin_weight_cache.cc
  DEPS dsf_core)
dsf_test(dsf_risk_test
  SOURCES normal_test.cc risk_operator_test.cc bin_weight_cache_test.cc
  DEPS dsf_risk)
