# A project outside dsf that uses an installed dsf through find_package
# (run by check_install.cmake, the ctest test dsf_install_test). It links
# only torch-free libraries, so it compiles in seconds.
cmake_minimum_required(VERSION 3.20)
project(dsf_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(dsf 0.1 REQUIRED)

add_executable(dsf_consumer main.cc)
target_link_libraries(dsf_consumer PRIVATE dsf::dsf_envs)
