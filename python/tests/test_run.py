"""dsf.load_run and the library: the files of a run as arrays, and ψ,
quantiles, values and choices equal to what the C++ library computes
through the CLI (`dsf eval`, `dsf transfer`)."""

import json
import os

import numpy as np
import pytest

import dsf
from conftest import run_cli


def cvar_value(z, tau, beta):
    """CVaR_β of the distribution with sorted values z in bins with edges
    tau: Σ_k [g(τ_{k+1}) − g(τ_k)] z_k, g(u) = min(u/β, 1) (the distortion
    of risk/risk_operator.cc)."""
    g = np.minimum(np.asarray(tau) / beta, 1.0)
    return float(np.sum(np.diff(g) * np.sort(z)))


def test_load_run_reads_the_files_of_the_run(sf_run):
    run = dsf.load_run(sf_run.path)
    assert run.config["env"] == "deep_sea_treasure"
    assert run.config["algorithm"] == "sfols"
    with open(os.path.join(run.path, "ccs.json")) as f:
        ccs = json.load(f)
    np.testing.assert_array_equal(run.ccs["vectors"], ccs["vectors"])
    np.testing.assert_array_equal(run.ccs["weights"], ccs["weights"])
    assert run.ccs["vectors"].shape == (len(run.library), 2)
    m = run.metrics["eval/expected_return"]
    assert list(m["iteration"]) == [1, 2, 3]  # one row per OLS iteration
    assert run.summary["iterations"] == 3
    # eval.csv: 5 test tasks per iteration, w on the simplex
    assert run.eval["w"].shape == (15, 2)
    np.testing.assert_allclose(run.eval["w"].sum(axis=1), 1.0)
    assert list(run.eval["task"][:5]) == [0, 1, 2, 3, 4]


def test_evaluate_equals_dsf_eval_byte_for_byte(dsf_binary, tmp_path, sf_run,
                                                dsf_run, deep_run):
    for run in (sf_run, dsf_run, deep_run):
        out = tmp_path / "eval.csv"
        cli = run_cli(dsf_binary, "eval", run.path, "--out", str(out))
        assert cli.returncode == 0, cli.stderr
        assert run.evaluate()["csv"] == out.read_text()


def test_value_at_s0_is_the_predicted_value_of_eval_csv(sf_run, dsf_run):
    # eval.csv's `predicted` is v̂(s0) = max_a max_i value(i, a) at the start
    # state of Deep Sea Treasure (deterministic); written with 17 digits
    env = dsf.make_env("deep_sea_treasure")
    s0, _ = env.reset(seed=0)
    for run in (sf_run, dsf_run):
        last = run.eval["iteration"] == run.eval["iteration"].max()
        for w, predicted in zip(run.eval["w"][last], run.eval["predicted"][last]):
            assert run.library.value(s0, w) == pytest.approx(predicted,
                                                             rel=1e-12, abs=1e-12)


def test_neutral_values_are_psi_dot_w(sf_run, dsf_run, deep_run):
    w = np.array([0.3, 0.7])
    for run in (sf_run, dsf_run):
        psi = run.library.psi(0)
        assert psi.shape == (len(run.library), 4, 2)
        np.testing.assert_allclose(run.library.action_values(0, w), psi @ w,
                                   rtol=1e-12, atol=1e-12)
    env = dsf.make_env("reacher")
    obs, _ = env.reset(seed=1)
    w4 = np.array([0.1, 0.2, 0.3, 0.4])
    psi = deep_run.library.psi(obs)
    np.testing.assert_allclose(deep_run.library.action_values(obs, w4),
                               psi @ w4, rtol=1e-5, atol=1e-6)
    assert deep_run.library.value(obs, w4) == pytest.approx(
        (psi @ w4).max(), rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("which", ["dsf_run", "deep_run"])
def test_quantiles_give_psi_and_the_cvar_values(request, which):
    run = request.getfixturevalue(which)
    lib = run.library
    if run.config["env"] == "reacher":
        obs = dsf.make_env("reacher").reset(seed=2)[0]
        w = np.array([0.4, 0.3, 0.2, 0.1])
    else:
        obs, w = 0, np.array([0.6, 0.4])
    q, tau, tau_hat = lib.quantiles(obs)
    p, a, n, d = q.shape
    assert (p, n, d) == (len(lib), lib.num_quantiles, len(w))
    assert tau.shape == (p, n + 1) and tau_hat.shape == (p, n)
    np.testing.assert_allclose(tau[:, 0], 0) and np.testing.assert_allclose(
        tau[:, -1], 1)
    assert np.all(np.diff(q, axis=2) >= 0)  # sorted per feature
    # ψ is the mean of D under the bin masses
    mass = np.diff(tau, axis=1)  # [P, N]
    np.testing.assert_allclose(lib.psi(obs),
                               np.einsum("pn,pand->pad", mass, q),
                               rtol=1e-5, atol=1e-6)
    # CVaR_0.25 of Dᵀw, the per-τ combination z_k = Σ_d w_d q_kd
    values = lib.action_values(obs, w, risk="cvar(0.25)")
    for i in range(p):
        for j in range(a):
            assert values[i, j] == pytest.approx(
                cvar_value(q[i, j] @ w, tau[i], 0.25), rel=1e-5, abs=1e-6)
    action, policy, value = lib.choose(obs, w, risk="cvar(0.25)")
    assert value == pytest.approx(values.max(), rel=1e-6, abs=1e-6)
    assert values[policy, action] == pytest.approx(values.max(), rel=1e-6,
                                                   abs=1e-6)
    assert lib.act(obs, w, risk="cvar(0.25)") == action


def test_act_follows_the_episode_of_dsf_transfer(dsf_binary, sf_run, dsf_run):
    # Deep Sea Treasure is deterministic: the episode acted out with
    # library.act from Python is the one `dsf transfer` runs, so its
    # discounted return wᵀΣγᵗφ is the transfer's realised return
    w = [0.35, 0.65]
    for run in (sf_run, dsf_run):
        t = dsf.transfer(run, w, episodes=1)
        env = dsf.make_env("deep_sea_treasure", w=w)
        obs, _ = env.reset(seed=0)
        ret, discount, done = 0.0, 1.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(run.library.act(obs, w))
            ret += discount * r
            discount *= env.gamma
            done = terminated or truncated
        assert ret == pytest.approx(t["return"], rel=1e-12, abs=1e-12)
        assert t["predicted"] == pytest.approx(
            run.library.value(0, w), rel=1e-12, abs=1e-12)
        cli = run_cli(dsf_binary, "transfer", run.path, "--w", "0.35,0.65",
                      "--episodes", "1")
        assert cli.returncode == 0, cli.stderr
        assert f"{t['predicted']:.4f}" in cli.stdout
        assert f"{t['optimal_return']:.4f}" in cli.stdout


def test_errors_carry_the_cli_messages(dsf_binary, tmp_path, sf_run, runs_dir):
    # not a directory, and not a run directory: NotFound, as `dsf transfer`
    for path in (str(tmp_path / "missing"), str(tmp_path)):
        with pytest.raises(dsf.NotFound) as caught:
            dsf.load_run(path)
        cli = run_cli(dsf_binary, "transfer", path, "--w", "0.5,0.5")
        assert cli.returncode == 2
        assert cli.stderr == f"error: {caught.value}\n"
    # an SF library has no quantiles and takes no risk
    with pytest.raises(dsf.InvalidArgument, match="no quantiles"):
        sf_run.library.quantiles(0)
    with pytest.raises(ValueError, match="no distribution"):
        sf_run.library.act(0, [0.5, 0.5], risk="cvar(0.25)")
    with pytest.raises(dsf.NotFound, match="unknown risk operator"):
        sf_run.library.act(0, [0.5, 0.5], risk="no_such_risk")
    # observations and tasks of the wrong shape
    with pytest.raises(dsf.InvalidArgument, match="2 finite numbers"):
        sf_run.library.act(0, [1.0])
    with pytest.raises(dsf.InvalidArgument, match="state"):
        sf_run.library.act(10_000, [0.5, 0.5])
    with pytest.raises(dsf.InvalidArgument, match="tabular policies"):
        sf_run.library.psi(np.zeros(dsf.make_env("deep_sea_treasure")
                                    .env_spec["obs_dim"]))
    # transfer refuses what `dsf transfer` refuses, with its message
    with pytest.raises(dsf.InvalidArgument) as caught:
        dsf.transfer(sf_run, [0.9, 0.9])
    cli = run_cli(dsf_binary, "transfer", sf_run.path, "--w", "0.9,0.9")
    assert cli.returncode == 2 and str(caught.value) in cli.stderr
