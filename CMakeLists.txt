cmake_minimum_required(VERSION 3.20)
# The one project version: `dsf --version`, summary.json and CITATION.cff
# report it.
project(dsf VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
# Position-independent code everywhere: the Python module (src/dsf/python)
# links the same static libraries as the binary.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)

option(DSF_BUILD_TESTS "Build the gtest suite" ON)
# The Python package (src/dsf/python); needs pybind11 for the Python found
# (tools/setup.sh builds it with build/venv, pip install . with its own).
option(DSF_BUILD_PYTHON "Build the Python package dsf" OFF)

# The git commit dsf is built from, read at every build for its provenance
# (cmake/git_state.cmake, the dsf_git_state target of
# src/dsf/experiments/CMakeLists.txt).
find_package(Git QUIET)
option(DSF_BUILD_BENCH "Build the Google Benchmark programs" ON)

find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

# cddlib in exact rational arithmetic (libcddgmp) for corner weights. Its .pc
# file links libcdd and libcddgmp together, whose dd_* symbols collide (double
# vs GMP rational), so only libcddgmp and GMP are linked, found directly.
find_path(CDD_INCLUDE_DIR cddlib/cdd.h)
find_library(CDD_GMP_LIBRARY cddgmp)
find_library(GMP_LIBRARY gmp)
if(NOT CDD_INCLUDE_DIR OR NOT CDD_GMP_LIBRARY OR NOT GMP_LIBRARY)
  message(FATAL_ERROR "cddlib (with GMP) not found: install the Debian package "
                      "libcdd-dev (tools/setup.sh does)")
endif()
add_library(dsf_cddlib INTERFACE)
target_include_directories(dsf_cddlib INTERFACE ${CDD_INCLUDE_DIR})
target_link_libraries(dsf_cddlib INTERFACE ${CDD_GMP_LIBRARY} ${GMP_LIBRARY})

# GLPK (no CMake config or .pc file) for the optimistic and worst-case LPs.
find_path(GLPK_INCLUDE_DIR glpk.h)
find_library(GLPK_LIBRARY glpk)
if(NOT GLPK_INCLUDE_DIR OR NOT GLPK_LIBRARY)
  message(FATAL_ERROR "GLPK not found: install the Debian package libglpk-dev "
                      "(tools/setup.sh does)")
endif()
add_library(dsf_glpk INTERFACE)
target_include_directories(dsf_glpk INTERFACE ${GLPK_INCLUDE_DIR})
target_link_libraries(dsf_glpk INTERFACE ${GLPK_LIBRARY})
# MuJoCo 2.2.2 for the continuous-control environments (docs/design.md §4.2).
# Debian's mujocoConfig.cmake also needs libqhull-dev to be installed.
find_package(mujoco QUIET)
if(NOT mujoco_FOUND)
  message(FATAL_ERROR "MuJoCo not found: install the Debian packages "
                      "libmujoco-dev and libqhull-dev (tools/setup.sh does)")
endif()
# libtorch 1.13 (Debian libtorch-dev) for the deep learners' networks, with
# OpenBLAS (libopenblas-dev) linked explicitly for its thread setter; without
# OpenBLAS installed libtorch silently uses reference BLAS, about 7x slower.
# Another libtorch, such as pytorch.org's CUDA build, is found first when
# -DCMAKE_PREFIX_PATH=/path/to/libtorch (or -DTorch_DIR=) names it, in a
# fresh build directory (docs/design.md §11, "Building against a CUDA
# libtorch").
find_package(Torch QUIET)
find_library(OPENBLAS_LIBRARY openblas)
if(NOT Torch_FOUND OR NOT OPENBLAS_LIBRARY)
  message(FATAL_ERROR "libtorch or OpenBLAS not found: install the Debian "
                      "packages libtorch-dev and libopenblas-dev "
                      "(tools/setup.sh does), or point CMAKE_PREFIX_PATH at "
                      "a libtorch distribution (docs/design.md §11)")
endif()
message(STATUS "libtorch ${Torch_VERSION} from ${Torch_DIR}")
# OpenMPI (Debian libopenmpi-dev + openmpi-bin), optional: with it `dsf
# sweep` under mpirun / srun shares the runs among the ranks (docs/design.md
# §9); without it a sweep runs on one process.
enable_language(C)  # FindMPI's C component needs a C compiler
find_package(MPI COMPONENTS C QUIET)
if(MPI_C_FOUND)
  message(STATUS "MPI found (${MPI_C_LIBRARIES}): dsf sweep runs under mpirun")
else()
  message(STATUS "MPI not found: dsf sweep runs on one process "
                 "(install libopenmpi-dev openmpi-bin for mpirun)")
endif()
if(DSF_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(DSF_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# dsf_library(NAME SOURCES ... DEPS ...): one static library per layer folder,
# installed and exported as dsf::NAME (cmake/install.cmake).
function(dsf_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src> $<INSTALL_INTERFACE:include>)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  set_property(GLOBAL APPEND PROPERTY DSF_LIBRARIES ${name})
endfunction()

# dsf_test(NAME SOURCES ... DEPS ... [EACH] [LEARNING Suite.Test ...]): a
# gtest binary registered with ctest. The LEARNING tests train a learner and
# check what it learned against a tolerance; each is a ctest test of its own
# with the label `learning` (`ctest -L learning`, run under several BLAS
# kernels by tools/check_portability.sh). The binary's other tests are one
# ctest test, NAME, run in one process: a process of a binary linked with
# libtorch spends about 1.3 s in libtorch's static initialisation before
# its first test (2-core Xeon), more than most tests take
# (dsf_algorithms_test: 64 tests in 2.0 s in one process, 99 s as 64
# processes). EACH registers them one ctest test each instead, for binaries
# whose tests take seconds each (the binary tests, the experiments), where
# running them side by side matters more.
function(dsf_test name)
  if(NOT DSF_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "EACH" "" "SOURCES;DEPS;LEARNING" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  # One libtorch/OpenMP and one OpenBLAS thread per test: ctest -j2 runs two
  # tests at once on 2 cores, and libtorch's default (a thread per core in
  # each pool) would oversubscribe them 4x (docs/design.md §10, nn/threads.h).
  set(environment
      "DSF_SOURCE_DIR=${PROJECT_SOURCE_DIR}\\;OMP_NUM_THREADS=1\\;OPENBLAS_NUM_THREADS=1")
  list(JOIN ARG_LEARNING ":" learning)
  if(ARG_EACH)
    # Discovery properties apply to every test it finds, so a binary with
    # learning tests is discovered twice with complementary gtest filters.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${learning}"
                         PROPERTIES ENVIRONMENT "${environment}")
  else()
    add_test(NAME ${name} COMMAND ${name} "--gtest_filter=-${learning}")
    set_tests_properties(${name} PROPERTIES ENVIRONMENT
      "DSF_SOURCE_DIR=${PROJECT_SOURCE_DIR};OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")
  endif()
  if(ARG_LEARNING)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${learning}"
                         PROPERTIES ENVIRONMENT "${environment}"
                                    LABELS learning)
  endif()
endfunction()

include(cmake/torch.cmake)
add_subdirectory(src/dsf)
if(DSF_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# install rules, the dsf:: package and its consumer test
include(cmake/install.cmake)
