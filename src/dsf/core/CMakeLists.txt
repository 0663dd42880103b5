dsf_library(dsf_core
  SOURCES crc32c.cc fields.cc rng.cc spec.cc text_table.cc weights.cc)
dsf_test(dsf_core_test
  SOURCES crc32c_test.cc fields_test.cc rng_test.cc spec_test.cc status_test.cc
          weights_test.cc
  DEPS dsf_core)
