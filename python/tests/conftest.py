"""Shared fixtures of the Python package's tests: the dsf binary (DSF_BINARY,
set by ctest) and small runs trained once per session."""

import os
import subprocess

import pytest

import dsf


@pytest.fixture(scope="session")
def dsf_binary() -> str:
    path = os.environ.get("DSF_BINARY") or dsf.commands._binary()
    assert os.path.exists(path), path
    return path


def run_cli(binary: str, *args: str) -> subprocess.CompletedProcess:
    """The dsf binary with args: its exit code, stdout and stderr."""
    return subprocess.run([binary, *args], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="session")
def runs_dir(tmp_path_factory) -> str:
    return str(tmp_path_factory.mktemp("runs"))


# Deep Sea Treasure with the exact learner: three OLS iterations, 5 test tasks.
SF_RUN = {
    "env": "deep_sea_treasure", "algorithm": "sfols",
    "learner": {"kind": "exact"}, "train": {"steps": 1},
    "ols": {"max_iterations": 3}, "eval": {"test_tasks": 5, "episodes": 1},
}

# Deep Sea Treasure with tabular DSFs (8 quantiles), 2 iterations of 3000 steps.
DSF_RUN = {
    "env": "deep_sea_treasure", "algorithm": "rdsfols",
    "learner": {"kind": "tabular_dsf",
                "tabular_dsf": {"num_quantiles": 8, "lr": 100.0,
                                "kappa": 100.0}},
    "train": {"steps": 3000, "epsilon": 1.0, "log_every": 1000},
    "ols": {"max_iterations": 2}, "eval": {"test_tasks": 5, "episodes": 1},
}

# Reacher with IQN DSF networks of width 16: one iteration of 300 steps.
DEEP_RUN = {
    "env": "reacher", "algorithm": "rdsfols",
    "learner": {"kind": "dsfdqn",
                "dsfdqn": {"batch_size": 16, "num_quantiles": 4,
                           "target_quantiles": 4, "eval_quantiles": 4,
                           "fractions": "sampled",
                           "network": {"hidden": 16},
                           "replay": {"capacity": 1000}}},
    "train": {"steps": 300, "log_every": 100},
    "ols": {"max_iterations": 1}, "eval": {"test_tasks": 2, "episodes": 1},
}


@pytest.fixture(scope="session")
def sf_run(runs_dir) -> dsf.Run:
    return dsf.train(SF_RUN, out=runs_dir, progress=False)


@pytest.fixture(scope="session")
def dsf_run(runs_dir) -> dsf.Run:
    return dsf.train(DSF_RUN, out=runs_dir, progress=False)


@pytest.fixture(scope="session")
def deep_run(runs_dir) -> dsf.Run:
    return dsf.train(DEEP_RUN, out=runs_dir, progress=False)
