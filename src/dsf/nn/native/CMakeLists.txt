# The native training engine (docs/design.md §5.1, §10): SF networks, their
# update and Adam on preallocated float32 buffers, with OpenBLAS's
# cblas_sgemm called directly. No libtorch: only its tests link dsf_nn, the
# libtorch networks they are checked against.
#
# Debian keeps cblas.h per OpenBLAS variant (openblas-pthread/, and a
# cblas.h chosen by update-alternatives that may be netlib's); the
# pthread variant's is the header of the OPENBLAS_LIBRARY the root
# CMakeLists.txt finds.
find_path(DSF_CBLAS_INCLUDE_DIR cblas.h
  PATHS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE}/openblas-pthread
        /usr/include/openblas
  NO_DEFAULT_PATH)
find_path(DSF_CBLAS_INCLUDE_DIR cblas.h)
if(NOT DSF_CBLAS_INCLUDE_DIR)
  message(FATAL_ERROR "cblas.h of OpenBLAS not found: install the Debian "
                      "package libopenblas-dev (tools/setup.sh does)")
endif()

dsf_library(dsf_nn_native
  SOURCES kernels.cc mlp.cc optim.cc sf_engine.cc dsf_net.cc dsf_td_loss.cc
          dsf_engine.cc dsf_stack.cc fraction_proposal.cc
  DEPS dsf_core dsf_risk ${OPENBLAS_LIBRARY})
target_include_directories(dsf_nn_native PRIVATE ${DSF_CBLAS_INCLUDE_DIR})
# `#pragma omp simd` on the fused loops (kernels.h) lets GCC vectorize a
# float sum in an order of its choosing, without OpenMP's runtime and
# without -ffast-math; -fno-math-errno lets it vectorize Adam's sqrt (no
# code here reads errno).
target_compile_options(dsf_nn_native PRIVATE -fopenmp-simd -fno-math-errno)

# Checked against libtorch autograd and torch::optim (dsf_nn's networks).
dsf_test(dsf_nn_native_test
  SOURCES mlp_test.cc optim_test.cc sf_engine_test.cc
  DEPS dsf_nn_native dsf_nn)
dsf_torch_sources(dsf_nn_native_test mlp_test.cc optim_test.cc
                  sf_engine_test.cc)
# Replaces the global operator new, so it runs alone.
dsf_test(dsf_nn_native_allocation_test
  SOURCES sf_engine_allocation_test.cc
  DEPS dsf_nn_native)

# The native DSF network, its loss and the DSFDQN update, checked against
# DsfNetworkImpl, nn/dsf_loss.h and DsfdqnLearner's update (dsf_agents).
dsf_test(dsf_nn_native_dsf_test
  SOURCES dsf_net_test.cc dsf_engine_test.cc dsf_stack_test.cc
  DEPS dsf_nn_native dsf_nn dsf_agents)
dsf_torch_sources(dsf_nn_native_dsf_test dsf_net_test.cc dsf_engine_test.cc)

# Replaces the global operator new, so it runs alone.
dsf_test(dsf_nn_native_dsf_allocation_test
  SOURCES dsf_engine_allocation_test.cc
  DEPS dsf_nn_native dsf_distributional)

# The FQF fraction proposal (fraction_proposal.h), checked against
# FractionProposalNetImpl, FractionLoss and torch::optim::Adam; its
# allocation test replaces the global operator new, so it runs alone.
dsf_test(dsf_nn_native_fraction_proposal_test
  SOURCES fraction_proposal_test.cc
  DEPS dsf_nn_native dsf_nn)
dsf_torch_sources(dsf_nn_native_fraction_proposal_test
                  fraction_proposal_test.cc)
dsf_test(dsf_nn_native_fraction_proposal_allocation_test
  SOURCES fraction_proposal_allocation_test.cc
  DEPS dsf_nn_native)
