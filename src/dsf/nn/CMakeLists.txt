# libtorch (Debian libtorch-dev) with OpenBLAS; see the root CMakeLists.txt.
dsf_library(dsf_nn
  SOURCES dsf_loss.cc network_config.cc networks.cc stacked_networks.cc
          threads.cc
  DEPS dsf_core dsf_distributional ${TORCH_LIBRARIES} ${OPENBLAS_LIBRARY})
dsf_torch_sources(dsf_nn dsf_loss.cc networks.cc stacked_networks.cc)
dsf_test(dsf_nn_test
  SOURCES networks_test.cc stacked_networks_test.cc
  DEPS dsf_nn)
dsf_torch_sources(dsf_nn_test networks_test.cc stacked_networks_test.cc)
dsf_test(dsf_loss_test
  SOURCES dsf_loss_test.cc
  DEPS dsf_nn dsf_distributional)
dsf_torch_sources(dsf_loss_test dsf_loss_test.cc)
add_subdirectory(native)
