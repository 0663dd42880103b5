"""dsf.make_env: the Gymnasium API over dsf's environments, checked by
gymnasium's own env_checker and against `dsf rollout`'s CSV."""

import csv
import io

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dsf
from conftest import run_cli

ENVS = [e["name"] for e in dsf.environments()]


def test_the_package_exports_every_name_it_lists():
    missing = [name for name in dsf.__all__ if not hasattr(dsf, name)]
    assert missing == []
    assert issubclass(dsf.InvalidArgument, ValueError)
    assert issubclass(dsf.NotFound, FileNotFoundError)
    assert dsf.__version__ == "0.1.0"


def test_registry_lists_the_environments():
    # the tabular and MuJoCo environments of docs/design.md §4
    assert {"deep_sea_treasure", "four_room", "reacher", "hopper",
            "swimmer", "chain"} <= set(ENVS)


@pytest.mark.parametrize("name", ENVS)
def test_check_env_passes(name):
    check_env(dsf.make_env(name), skip_render_check=True)


@pytest.mark.parametrize("name", ENVS)
def test_check_env_passes_in_the_multi_objective_form(name):
    env = dsf.make_env(name, multi_objective=True)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=0)
    _, reward, _, _, info = env.step(env.action_space.sample())
    assert reward.shape == (env.feature_dim,)
    assert env.reward_space.contains(reward)
    np.testing.assert_array_equal(reward, info["phi"].astype(np.float32))


def rollout_rows(binary, name, steps, seed):
    cli = run_cli(binary, "rollout", name, "--steps", str(steps),
                  "--seed", str(seed))
    assert cli.returncode == 0, cli.stderr
    return list(csv.DictReader(io.StringIO(cli.stdout)))


def columns(row, prefix):
    keys = sorted((k for k in row if k.startswith(prefix)),
                  key=lambda k: int(k[len(prefix):]))
    return np.array([float(row[k]) for k in keys])


@pytest.mark.parametrize("name", ENVS)
def test_200_steps_give_the_phi_of_dsf_rollout(dsf_binary, name):
    # `dsf rollout` takes random actions; the same actions replayed through
    # Python from the same seed must give the same φ, x and flags: the CSV
    # writes doubles with 17 significant digits, so equality is exact
    seed = 3
    rows = rollout_rows(dsf_binary, name, 200, seed)
    env = dsf.make_env(name, multi_objective=True)
    first = True
    steps = 0
    for row in rows:
        if row["t"] == "0":  # a reset row
            obs, info = env.reset(seed=seed if first else None)
            first = False
        else:
            obs, reward, terminated, truncated, info = env.step(
                int(row["action"]))
            steps += 1
            np.testing.assert_array_equal(info["phi"], columns(row, "phi_"))
            assert terminated == (row["terminated"] == "1")
            assert truncated == (row["truncated"] == "1")
        x = env.observe(obs) if env.tabular else obs
        np.testing.assert_array_equal(x, columns(row, "obs_").astype(np.float32))
    assert steps == 200


def test_scalar_reward_is_w_dot_phi():
    env = dsf.make_env("deep_sea_treasure", w=[0.25, 0.75])
    env.reset(seed=0)
    _, reward, _, _, info = env.step(1)  # down: the first treasure, 0.7
    assert reward == pytest.approx(0.25 * info["phi"][0] + 0.75 * info["phi"][1])
    env.w = [1.0, 0.0]
    assert list(env.w) == [1.0, 0.0]


def test_reset_with_a_seed_repeats_the_episode():
    env = dsf.make_env("reacher")
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_unknown_environment_raises_the_cli_message(dsf_binary):
    with pytest.raises(dsf.Error) as caught:
        dsf.make_env("no_such_env")
    cli = run_cli(dsf_binary, "rollout", "no_such_env", "--steps", "1")
    assert cli.returncode == 2
    assert str(caught.value) in cli.stderr
    assert "deep_sea_treasure" in str(caught.value)  # it lists what exists


def test_bad_parameter_raises_invalid_argument():
    with pytest.raises(dsf.Error, match="states"):
        dsf.make_env("chain(states=-1)")


def test_step_before_reset_and_after_the_end_are_errors():
    env = dsf.make_env("chain(states=3)")
    with pytest.raises(dsf.FailedPrecondition, match="reset"):
        env.step(0)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(0)
        done = terminated or truncated
    with pytest.raises(dsf.FailedPrecondition, match="ended"):
        env.step(0)


def test_bad_actions_weights_and_seeds_are_errors():
    env = dsf.make_env("deep_sea_treasure")
    env.reset(seed=0)
    with pytest.raises(dsf.InvalidArgument, match="actions 0..3"):
        env.step(4)
    with pytest.raises(ValueError, match="2 finite numbers"):
        env.w = [1.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="finite"):
        env.w = [np.nan, 1.0]
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(dsf.InvalidArgument, match="multi-objective"):
        dsf.make_env("deep_sea_treasure", w=[1, 0], multi_objective=True)


def test_tabular_observations_are_state_indices_with_their_encoding():
    env = dsf.make_env("four_room")
    obs, _ = env.reset(seed=0)
    assert isinstance(obs, int) and env.observation_space.contains(obs)
    x = env.observe(obs)
    assert x.shape == (env.env_spec["obs_dim"],) and x.dtype == np.float32
    with pytest.raises(dsf.InvalidArgument, match="state"):
        env.observe(env.observation_space.n)


def test_mujoco_actions_are_control_vectors():
    env = dsf.make_env("reacher")
    controls = np.array([env.control_of(a) for a in range(env.action_space.n)])
    assert controls.shape[1] == 2  # two actuators, each in [-1, 1]
    assert np.all(np.abs(controls) <= 1)
    assert len(dsf.make_env("four_room").control_of(0)) == 0
