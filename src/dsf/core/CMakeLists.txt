dsf_library(dsf_core SOURCES rng.cc spec.cc weights.cc)
dsf_test(dsf_core_test SOURCES rng_test.cc spec_test.cc status_test.cc weights_test.cc DEPS dsf_core)
