# Layers depend only downward (docs/design.md §3); each folder is one library
# target.
add_subdirectory(core)
add_subdirectory(envs)
add_subdirectory(risk)
add_subdirectory(distributional)
add_subdirectory(nn)
add_subdirectory(agents)
add_subdirectory(algorithms)
add_subdirectory(experiments)
add_subdirectory(cli)
if(DSF_BUILD_PYTHON)
  add_subdirectory(python)
endif()
