# envs: the Environment interface, the registry and the environments
# (docs/design.md §4). dsf_envs_tabular holds the tabular worlds and their exact
# oracles; dsf_envs_mujoco the MuJoCo environments with their model handles
# and the ActionDiscretizer; dsf_envs is the registry over every family.
dsf_library(dsf_envs_tabular
  SOURCES
    tabular/tabular_model.cc
    tabular/tabular_env.cc
    tabular/deep_sea_treasure.cc
    tabular/four_room.cc
    tabular/random_mdp.cc
    tabular/oracles.cc
    tabular/chain.cc
  DEPS dsf_core)
dsf_library(dsf_envs_mujoco
  SOURCES
    action_discretizer.cc
    mujoco/mujoco_model.cc
    mujoco/mujoco_env.cc
    mujoco/reacher.cc
    mujoco/hopper.cc
    mujoco/swimmer.cc
  DEPS dsf_core mujoco::mujoco)
# the models directory the build falls back to when DSF_MODELS_DIR is unset
target_compile_definitions(dsf_envs_mujoco PRIVATE
  DSF_DEFAULT_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
dsf_library(dsf_envs SOURCES registry.cc DEPS dsf_envs_tabular dsf_envs_mujoco)

dsf_test(dsf_envs_tabular_test
  SOURCES
    tabular/tabular_model_test.cc
    tabular/tabular_env_test.cc
    tabular/deep_sea_treasure_test.cc
    tabular/four_room_test.cc
    tabular/random_mdp_test.cc
    tabular/oracles_test.cc
    tabular/chain_test.cc
  DEPS dsf_envs_tabular)
dsf_test(dsf_envs_mujoco_test
  SOURCES
    action_discretizer_test.cc
    mujoco/mujoco_model_test.cc
    mujoco/reacher_test.cc
  DEPS dsf_envs_mujoco)
dsf_test(dsf_envs_test SOURCES registry_test.cc conformance_test.cc DEPS dsf_envs)
# the hopper and swimmer tests also make them by name through the registry
dsf_test(dsf_envs_locomotion_test
  SOURCES mujoco/hopper_test.cc mujoco/swimmer_test.cc
  DEPS dsf_envs)
# its own binary: it replaces the global operator new to count allocations
dsf_test(dsf_envs_step_allocation_test
  SOURCES mujoco/step_allocation_test.cc
  DEPS dsf_envs_mujoco)
