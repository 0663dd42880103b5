# cmake -DBUILD_DIR=<build> -DWORK_DIR=<scratch> -DCONSUMER_DIR=<this folder>
#       -DGENERATOR=<generator> -DCXX_COMPILER=<c++> -DVERSION=<x.y.z>
#       -P check_install.cmake
#
# The ctest test dsf_install_test (cmake/install.cmake): installs the
# component `dsf` of BUILD_DIR into WORK_DIR/prefix, checks the installed
# headers, builds and runs this folder's consumer project against it with
# find_package(dsf), and runs the installed binary: `dsf --version`, and
# `dsf plot` finding prefix/share/dsf/dsf_plot.py. Writes only under
# WORK_DIR, which it empties first.
cmake_minimum_required(VERSION 3.20)
foreach(var BUILD_DIR WORK_DIR CONSUMER_DIR GENERATOR CXX_COMPILER VERSION)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "check_install.cmake: -D${var}=... is missing")
  endif()
endforeach()

set(prefix ${WORK_DIR}/prefix)
# the prefix as a regex that matches it literally
string(REGEX REPLACE "([][+.*?()^$|\\])" "\\\\\\1" prefix_regex
       "${prefix}")
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

# run(NAME COMMAND...): runs COMMAND, fails the test unless it exits 0;
# its output is in NAME_out and NAME_err
macro(run name)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE ${name}_rc
                  OUTPUT_VARIABLE ${name}_out ERROR_VARIABLE ${name}_err)
  if(NOT ${name}_rc EQUAL 0)
    string(REPLACE ";" " " command "${ARGN}")
    message(FATAL_ERROR "${name} failed (${${name}_rc}): ${command}\n"
                        "${${name}_out}${${name}_err}")
  endif()
endmacro()

# expect(NAME TEXT REGEX): TEXT matches REGEX
function(expect name text regex)
  if(NOT text MATCHES "${regex}")
    message(FATAL_ERROR "${name}: expected a match of '${regex}' in:\n${text}")
  endif()
endfunction()

# install the component dsf only, as a packager would
run(install ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix}
            --component dsf)
foreach(file bin/dsf share/dsf/dsf_plot.py lib/cmake/dsf/dsfConfig.cmake
             lib/cmake/dsf/dsfConfigVersion.cmake
             lib/cmake/dsf/dsfTargets.cmake lib/libdsf_core.a
             include/dsf/envs/registry.h share/dsf/models/reacher.xml
             share/dsf/models/hopper.xml share/dsf/models/swimmer.xml)
  if(NOT EXISTS ${prefix}/${file})
    message(FATAL_ERROR "not installed: ${prefix}/${file}")
  endif()
endforeach()

# the installed headers: none test-only or the binary's own, and every
# quoted include is a dsf header that was installed too (none names the
# generated dsf_git_state.h, a private include of dsf_experiments)
file(GLOB_RECURSE headers RELATIVE ${prefix}/include ${prefix}/include/*)
foreach(header IN LISTS headers)
  if(header MATCHES "_test\\.h$|test_util\\.h$|^dsf/cli/" OR
     NOT header MATCHES "^dsf/.*\\.h$")
    message(FATAL_ERROR "installed but not a public header: ${header}")
  endif()
  file(STRINGS ${prefix}/include/${header} includes
       REGEX "^[ \t]*#[ \t]*include[ \t]*\"")
  foreach(line IN LISTS includes)
    string(REGEX REPLACE "^[^\"]*\"([^\"]*)\".*$" "\\1" included "${line}")
    if(NOT EXISTS ${prefix}/include/${included})
      message(FATAL_ERROR "${header} includes \"${included}\", which is not "
                          "installed")
    endif()
  endforeach()
endforeach()

# the consumer project, configured against the install alone
run(configure ${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/consumer
              -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
              -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix}
              -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
file(STRINGS ${WORK_DIR}/consumer/CMakeCache.txt dsf_dir REGEX "^dsf_DIR:")
expect("consumer's dsf_DIR" "${dsf_dir}" "=${prefix_regex}/lib/cmake/dsf$")
run(build ${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
run(consumer ${WORK_DIR}/consumer/dsf_consumer)
expect(dsf_consumer "${consumer_out}"
       "env deep_sea_treasure states [0-9]+ actions 4 features 2\n")
expect(dsf_consumer "${consumer_out}" "step down phi 0.7 -1 terminated 1\n")
# 23.7 * 0.99^18, the farthest treasure (deep_sea_treasure_test.cc)
expect(dsf_consumer "${consumer_out}"
       "optimal action 3 value 19.7779761464\n")

# the installed binary
run(version ${prefix}/bin/dsf --version)
string(REPLACE "." "\\." version_regex "${VERSION}")
expect("dsf --version" "${version_out}" "^dsf ${version_regex}\n")

# `dsf plot` runs the installed script: an interpreter that prints what it
# was given shows which script, then the real one its own error for a
# folder without runs (not "cannot find the plot script")
set(fake_python ${WORK_DIR}/fake_python)
file(WRITE ${fake_python} "#!/bin/sh\necho \"script $1\"\n")
file(CHMOD ${fake_python} PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE)
file(MAKE_DIRECTORY ${WORK_DIR}/no_runs)
run(plot_fake ${CMAKE_COMMAND} -E env DSF_PYTHON=${fake_python}
              ${prefix}/bin/dsf plot ${WORK_DIR}/no_runs
              --out ${WORK_DIR}/figure.png)
expect("dsf plot (fake python)" "${plot_fake_out}"
       "^script ${prefix_regex}/share/dsf/dsf_plot\\.py\n")
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=DSF_PYTHON
                        ${prefix}/bin/dsf plot ${WORK_DIR}/no_runs
                        --out ${WORK_DIR}/figure.png
                RESULT_VARIABLE plot_rc ERROR_VARIABLE plot_err
                OUTPUT_VARIABLE plot_out)
if(NOT plot_rc EQUAL 2)
  message(FATAL_ERROR "dsf plot on a folder without runs: exit ${plot_rc}, "
                      "expected 2\n${plot_out}${plot_err}")
endif()
expect("dsf plot" "${plot_err}" "error: '[^']*no_runs' holds no run directory")
message(STATUS "dsf_install_test: installed into ${prefix}, consumer built "
               "and run, dsf --version and dsf plot work")
