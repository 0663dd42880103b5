# cmake -DSOURCE_DIR=<repo> -P cmake/check_torch_headers.cmake
#
# Fails when a header under src/dsf outside nn/ and the deep learners
# includes libtorch: a <torch/...>, <ATen/...>, <c10/...> or
# <caffe2/...> header, or a dsf header that includes one (directly or
# through another dsf header). libtorch's headers are ~200k preprocessed
# lines; a translation unit that includes them compiles ~10x slower,
# so they stay in the headers whose interface is tensors.
cmake_minimum_required(VERSION 3.20)
if(NOT SOURCE_DIR)
  message(FATAL_ERROR "usage: cmake -DSOURCE_DIR=<repo> -P ${CMAKE_CURRENT_LIST_FILE}")
endif()

# the headers that may include libtorch, relative to src/
set(allowed
    dsf/agents/deep_training.h
    dsf/agents/deep_policy.h
    dsf/agents/deep_test_util.h
    dsf/agents/dsfdqn.h
    dsf/agents/sfdqn.h
    dsf/algorithms/batched_gpi.h)
set(torch_include_regex "^[ \t]*#[ \t]*include[ \t]*<(torch|ATen|c10|caffe2)/")
set(dsf_include_regex "^[ \t]*#[ \t]*include[ \t]*\"(dsf/[^\"]+)\"")

file(GLOB_RECURSE headers RELATIVE "${SOURCE_DIR}/src" "${SOURCE_DIR}/src/dsf/*.h")

# carriers: the headers that include libtorch, directly at first
set(carriers "")
foreach(header IN LISTS headers)
  file(STRINGS "${SOURCE_DIR}/src/${header}" lines REGEX "#[ \t]*include")
  set(includes_${header} "")
  foreach(line IN LISTS lines)
    if(line MATCHES "${torch_include_regex}")
      list(APPEND carriers ${header})
      set(direct_${header} "${line}")
    elseif(line MATCHES "${dsf_include_regex}")
      list(APPEND includes_${header} ${CMAKE_MATCH_1})
    endif()
  endforeach()
endforeach()
list(REMOVE_DUPLICATES carriers)

# then those that include a carrier, until nothing changes
set(changed TRUE)
while(changed)
  set(changed FALSE)
  foreach(header IN LISTS headers)
    if(header IN_LIST carriers)
      continue()
    endif()
    foreach(included IN LISTS includes_${header})
      if(included IN_LIST carriers)
        list(APPEND carriers ${header})
        set(direct_${header} "#include \"${included}\"")
        set(changed TRUE)
        break()
      endif()
    endforeach()
  endforeach()
endwhile()

set(offenders "")
foreach(header IN LISTS carriers)
  if(header MATCHES "^dsf/nn/" OR header IN_LIST allowed)
    continue()
  endif()
  list(APPEND offenders "  src/${header}: ${direct_${header}}")
endforeach()
if(offenders)
  list(JOIN offenders "\n" offenders)
  message(FATAL_ERROR
          "these headers include libtorch but are not in nn/ or the deep "
          "learners:\n${offenders}\nmove what they need into a torch-free "
          "header (as nn/network_config.h) or into their .cc, or add the "
          "header to `allowed` in ${CMAKE_CURRENT_LIST_FILE} if its "
          "interface is tensors")
endif()
list(LENGTH carriers n)
message(STATUS "libtorch stays in nn/ and the deep learners (${n} headers)")
