# Config files (TOML): reading, --set overrides, validation and writing
# (config_io.h) need only core, so dsf_config_io and its tests build without
# the layers below. RunConfig (run_config.h), the schema of a run, names the
# configs of every layer below.
dsf_library(dsf_config_io
  SOURCES config_io.cc config_override.cc config_write.cc value_text.cc
  DEPS dsf_core tomlplusplus::tomlplusplus)
dsf_test(dsf_config_io_test SOURCES config_io_test.cc DEPS dsf_config_io)

dsf_library(dsf_run_config
  SOURCES run_config.cc
  DEPS dsf_config_io dsf_agents dsf_algorithms dsf_envs dsf_nn)
dsf_test(dsf_run_config_test SOURCES run_config_test.cc DEPS dsf_run_config)
