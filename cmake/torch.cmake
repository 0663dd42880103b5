# libtorch's share of the compile time. <torch/torch.h> is ~260k
# preprocessed lines, ~10 s of each translation unit that includes it on
# the 2-core dev machine, against ~2 s for one without it. So libtorch
# stays in nn/ and the deep learners' headers (checked below), and the
# translation units that include it share one precompiled <torch/torch.h>:
# dsf_nn builds it (a ~600 MB .gch, ~30 s) and the other targets reuse it.

option(DSF_PRECOMPILE_TORCH
       "Compile the libtorch sources with a precompiled <torch/torch.h>" ON)

# dsf_torch_sources(TARGET SOURCE...): the sources of TARGET that include
# libtorch. They compile with the precompiled <torch/torch.h> (dsf_nn's,
# which must be defined first unless TARGET is dsf_nn); the target's other
# sources skip it, since loading it costs a torch-free source ~4 s. A
# target that does not exist (a test with DSF_BUILD_TESTS off) is skipped.
function(dsf_torch_sources target)
  if(NOT DSF_PRECOMPILE_TORCH OR NOT TARGET ${target})
    return()
  endif()
  get_target_property(sources ${target} SOURCES)
  foreach(source IN LISTS ARGN)
    if(NOT source IN_LIST sources)
      message(FATAL_ERROR "dsf_torch_sources: ${source} is not a source of "
                          "${target} (${sources})")
    endif()
  endforeach()
  if(target STREQUAL "dsf_nn")
    target_precompile_headers(dsf_nn PRIVATE <torch/torch.h>)
  else()
    # the same compile flags as dsf_nn's, whose libtorch they link
    target_precompile_headers(${target} REUSE_FROM dsf_nn)
    # dsf_nn is compiled -fPIC (position-independent code, for the Python
    # module); an executable would get -fPIE, and GCC refuses a header
    # precompiled under the other setting
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "EXECUTABLE")
      set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
      target_compile_options(${target} PRIVATE -fPIC)
    endif()
  endif()
  foreach(source IN LISTS sources)
    if(NOT source IN_LIST ARGN)
      set_property(SOURCE ${source} PROPERTY SKIP_PRECOMPILE_HEADERS ON)
    endif()
  endforeach()
endfunction()

# No header outside nn/ and the deep learners includes libtorch.
if(DSF_BUILD_TESTS)
  add_test(NAME dsf_torch_headers_test
           COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -P ${PROJECT_SOURCE_DIR}/cmake/check_torch_headers.cmake)
endif()
