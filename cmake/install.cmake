# `cmake --install build --prefix P --component dsf` installs dsf for use by
# another CMake project (docs/design.md §11):
#
#   P/bin/dsf                         the binary
#   P/lib/libdsf_*.a                  every dsf_library(), exported as dsf::NAME
#   P/include/dsf/<layer>/...h        their headers (not the test-only ones)
#   P/share/dsf/dsf_plot.py           `dsf plot`'s script (plot_launcher.cc
#                                     looks for it at bin/../share/dsf)
#   P/lib/cmake/dsf/dsfConfig.cmake   find_package(dsf), with dsfTargets.cmake
#
# Every rule is in the component `dsf`; `pip install .` installs only the
# component `python` (src/dsf/python), so the two do not mix.
include(CMakePackageConfigHelpers)

set(dsf_install_cmake_dir lib/cmake/dsf)

# The static libraries, the binary, and the interface targets the libraries
# link (their link interfaces name them). Each library's PUBLIC include
# directory is src/ in the build tree and include/ once installed
# (dsf_library()).
get_property(dsf_libraries GLOBAL PROPERTY DSF_LIBRARIES)
install(TARGETS ${dsf_libraries} dsf_cddlib dsf_glpk dsf
        EXPORT dsfTargets
        ARCHIVE DESTINATION lib COMPONENT dsf
        RUNTIME DESTINATION bin COMPONENT dsf)

# The public headers, by layer. cli/ is the binary's own (no library), and
# *_test.h / *test_util.h are helpers of the gtest binaries.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/src/dsf/
        DESTINATION include/dsf
        COMPONENT dsf
        FILES_MATCHING PATTERN "*.h"
        PATTERN "*_test.h" EXCLUDE
        PATTERN "*test_util.h" EXCLUDE
        PATTERN "cli" EXCLUDE
        PATTERN "python" EXCLUDE)

install(FILES ${PROJECT_SOURCE_DIR}/tools/dsf_plot.py
        DESTINATION share/dsf
        COMPONENT dsf)
# the MuJoCo models, found beside the binary (envs/mujoco/mujoco_model.h)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/
        DESTINATION share/dsf/models
        COMPONENT dsf)

# dsfTargets.cmake (the imported dsf:: targets) and the config that finds
# what their link interfaces name before including it.
install(EXPORT dsfTargets
        NAMESPACE dsf::
        DESTINATION ${dsf_install_cmake_dir}
        COMPONENT dsf)
if(MPI_C_FOUND)
  set(DSF_CONFIG_WITH_MPI ON)
else()
  set(DSF_CONFIG_WITH_MPI OFF)
endif()
configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/dsfConfig.cmake.in
  ${PROJECT_BINARY_DIR}/dsfConfig.cmake
  INSTALL_DESTINATION ${dsf_install_cmake_dir})
# 0.x: a new minor version may change the interface
write_basic_package_version_file(
  ${PROJECT_BINARY_DIR}/dsfConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/dsfConfig.cmake
              ${PROJECT_BINARY_DIR}/dsfConfigVersion.cmake
        DESTINATION ${dsf_install_cmake_dir}
        COMPONENT dsf)

# Installs into the build tree, then builds and runs tests/consumer against
# it, and runs the installed binary (tests/consumer/check_install.cmake).
if(DSF_BUILD_TESTS)
  add_test(NAME dsf_install_test
           COMMAND ${CMAKE_COMMAND}
                   -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DWORK_DIR=${PROJECT_BINARY_DIR}/install_test
                   -DCONSUMER_DIR=${PROJECT_SOURCE_DIR}/tests/consumer
                   "-DGENERATOR=${CMAKE_GENERATOR}"
                   -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                   -DVERSION=${PROJECT_VERSION}
                   -P ${PROJECT_SOURCE_DIR}/tests/consumer/check_install.cmake)
  set_tests_properties(dsf_install_test PROPERTIES TIMEOUT 300)
endif()
