dsf_library(dsf_core SOURCES rng.cc weights.cc)
dsf_test(dsf_core_test SOURCES weights_test.cc rng_test.cc status_test.cc DEPS dsf_core)
