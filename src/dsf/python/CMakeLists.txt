# The Python package dsf (docs/design.md §12): the extension module _dsf,
# built from the same static libraries as the binary, and beside it in
# <build>/python/dsf/ the package's Python files and bin/dsf (the binary
# that dsf.train and dsf.sweep run), so that PYTHONPATH=<build>/python
# imports the package built here. `pip install .` (pyproject.toml) builds
# the same target and installs the `python` component into the wheel.
find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(FATAL_ERROR
    "pybind11 not found for ${Python_EXECUTABLE}: install the pinned "
    "python/requirements.txt into it (tools/setup.sh does, into build/venv) "
    "and pass -Dpybind11_DIR=$(python -m pybind11 --cmakedir)")
endif()

set(package_dir ${PROJECT_BINARY_DIR}/python/dsf)
pybind11_add_module(_dsf module.cc env_binding.cc run_binding.cc)
target_link_libraries(_dsf PRIVATE dsf_sweep dsf_experiments)
target_compile_definitions(_dsf PRIVATE DSF_VERSION="${PROJECT_VERSION}")
set_target_properties(_dsf PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${package_dir})

# python/dsf/*.py copied beside the module, and bin/dsf linked to the binary
file(GLOB package_sources CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/python/dsf/*.py)
set(package_copies)
foreach(source ${package_sources})
  get_filename_component(name ${source} NAME)
  add_custom_command(OUTPUT ${package_dir}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source} ${package_dir}/${name}
    DEPENDS ${source})
  list(APPEND package_copies ${package_dir}/${name})
endforeach()
add_custom_target(dsf_python_package ALL
  DEPENDS ${package_copies}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${package_dir}/bin
  COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:dsf>
          ${package_dir}/bin/dsf
  COMMENT "Assembling the Python package in ${package_dir}")
add_dependencies(dsf_python_package _dsf dsf)

install(TARGETS _dsf LIBRARY DESTINATION dsf COMPONENT python)
install(TARGETS dsf RUNTIME DESTINATION dsf/bin COMPONENT python)
install(FILES ${PROJECT_SOURCE_DIR}/tools/dsf_plot.py
        DESTINATION dsf/share/dsf COMPONENT python)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/
        DESTINATION dsf/share/dsf/models COMPONENT python)

# pytest, one ctest test per file of python/tests/ (ctest -j2 runs two)
if(DSF_BUILD_TESTS)
  file(GLOB python_tests CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/python/tests/test_*.py)
  foreach(test_file ${python_tests})
    get_filename_component(test_name ${test_file} NAME_WE)
    add_test(NAME python.${test_name}
             COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                     ${test_file}
             WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
    set_tests_properties(python.${test_name} PROPERTIES TIMEOUT 600
      ENVIRONMENT
      "PYTHONPATH=${PROJECT_BINARY_DIR}/python;DSF_BINARY=$<TARGET_FILE:dsf>;DSF_SOURCE_DIR=${PROJECT_SOURCE_DIR};OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")
  endforeach()
endif()
