# Config files (TOML) need only core; the run loop needs every layer below.
dsf_library(dsf_config_io SOURCES config_io.cc
            DEPS dsf_core tomlplusplus::tomlplusplus)
dsf_test(dsf_config_io_test SOURCES config_io_test.cc DEPS dsf_config_io)
