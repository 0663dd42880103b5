"""dsf.train, dsf.sweep and dsf.transfer: the CLI's commands from Python,
with its files, its progress and its error messages."""

import _thread
import os
import threading
import time

import numpy as np
import pytest

import dsf
from conftest import SF_RUN, run_cli

SOURCE = os.environ.get("DSF_SOURCE_DIR",
                        os.path.join(os.path.dirname(__file__), "..", ".."))


def test_a_dict_config_trains_the_run_the_cli_trains(dsf_binary, tmp_path,
                                                      sf_run):
    # the same config through `dsf train` gives the same value vectors
    config = tmp_path / "dst.toml"
    config.write_text(
        'env = "deep_sea_treasure"\nalgorithm = "sfols"\n'
        '[learner]\nkind = "exact"\n[train]\nsteps = 1\n'
        '[ols]\nmax_iterations = 3\n[eval]\ntest_tasks = 5\nepisodes = 1\n')
    cli = run_cli(dsf_binary, "train", str(config), "--out",
                  str(tmp_path / "cli"), "--progress", "none")
    assert cli.returncode == 0, cli.stderr
    cli_run = dsf.load_run(tmp_path / "cli" / os.path.basename(sf_run.path))
    np.testing.assert_array_equal(cli_run.ccs["vectors"], sf_run.ccs["vectors"])
    assert cli_run.config == sf_run.config | {"out_dir": str(tmp_path / "cli")}


def test_a_config_file_with_overrides_and_its_progress(tmp_path, capsys):
    run = dsf.train(os.path.join(SOURCE, "configs", "dst_sfols_exact.toml"),
                    overrides={"ols.max_iterations": 2, "eval.test_tasks": 3},
                    out=tmp_path)
    assert run.summary["iterations"] == 2
    assert run.config["eval"]["test_tasks"] == 3
    printed = capsys.readouterr().out
    assert "iteration" in printed  # the run's own report lines come through


def test_bad_configs_raise_the_cli_messages(dsf_binary, tmp_path):
    with pytest.raises(dsf.InvalidArgument) as caught:
        dsf.train(SF_RUN, overrides=["train.no_such_key=1"], out=tmp_path)
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    cli = run_cli(dsf_binary, "train", str(empty), "--set",
                  "train.no_such_key=1", "--out", str(tmp_path))
    assert cli.returncode == 2
    assert "no_such_key" in str(caught.value)
    # the messages name the key alike (the CLI's names its file)
    assert str(caught.value).split(": ", 1)[1] in cli.stderr
    with pytest.raises(dsf.NotFound):
        dsf.train(str(tmp_path / "missing.toml"))
    with pytest.raises(dsf.InvalidArgument, match="sweep file"):
        dsf.train(os.path.join(SOURCE, "configs", "main_reacher.toml"))
    with pytest.raises(dsf.InvalidArgument, match="resume"):
        dsf.train(SF_RUN, resume=tmp_path)
    with pytest.raises(dsf.InvalidArgument, match="overrides"):
        dsf.train(SF_RUN, overrides="seed=1")
    with pytest.raises(dsf.InvalidArgument, match="overrides"):
        dsf.train(SF_RUN, overrides=7)


def test_an_existing_run_needs_overwrite(tmp_path):
    dsf.train(SF_RUN, out=tmp_path, progress=False)
    with pytest.raises(dsf.Error, match="overwrite"):
        dsf.train(SF_RUN, out=tmp_path, progress=False)
    run = dsf.train(SF_RUN, out=tmp_path, progress=False, overwrite=True)
    assert run.summary["iterations"] == 3


# FourRoom with tabular SFs: 4 iterations of 200,000 steps (≈ 0.3 s each)
SLOW_RUN = {
    "env": "four_room", "algorithm": "sfols",
    "learner": {"kind": "tabular_sf"},
    "train": {"steps": 200_000, "epsilon": 0.5, "log_every": 100_000},
    "ols": {"max_iterations": 4}, "eval": {"test_tasks": 3, "episodes": 1},
}


def test_ctrl_c_stops_the_run_and_resume_finishes_it(tmp_path):
    # Ctrl-C (a KeyboardInterrupt in the main thread, raised here as soon
    # as the first iteration's ccs.json exists) stops the child `dsf
    # train`; resuming gives the files of an uninterrupted run
    full = dsf.train(SLOW_RUN, out=tmp_path / "full", progress=False)
    run_dir = tmp_path / "part" / os.path.basename(full.path)
    done = threading.Event()

    def interrupt_after_the_first_iteration():
        while not done.is_set():
            if (run_dir / "ccs.json").exists():
                _thread.interrupt_main()
                return
            time.sleep(0.002)

    watcher = threading.Thread(target=interrupt_after_the_first_iteration)
    watcher.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            dsf.train(SLOW_RUN, out=tmp_path / "part", progress=False)
    finally:
        done.set()
        watcher.join()
    assert not (run_dir / "summary.json").exists()  # stopped before the end
    resumed = dsf.train(resume=run_dir, progress=False)
    np.testing.assert_array_equal(resumed.ccs["vectors"], full.ccs["vectors"])
    assert (run_dir / "eval.csv").read_text() == \
        open(os.path.join(full.path, "eval.csv")).read()
    # resuming a finished run changes nothing
    before = (run_dir / "eval.csv").read_text()
    dsf.train(resume=run_dir, progress=False)
    assert (run_dir / "eval.csv").read_text() == before


def test_sweep_runs_the_grid_and_skips_finished_runs(tmp_path):
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(
        f'base = "{os.path.join(SOURCE, "configs", "dst_sfols_exact.toml")}"\n'
        '[ols]\nmax_iterations = 2\n[eval]\ntest_tasks = 3\n'
        '[grid]\nseed = [0, 1]\n')
    s = dsf.sweep(sweep_file, out=tmp_path / "out", progress=False)
    assert len(s.names) == 2
    # summary.csv: one row per run and iteration
    assert s.summary["run"] == [s.names[0]] * 2 + [s.names[1]] * 2
    assert s.summary["iteration"] == ["1", "2"] * 2
    for name in s.names:
        assert s.run(name).summary["iterations"] == 2
    again = dsf.sweep(sweep_file, out=tmp_path / "out", progress=False)
    assert again.names == s.names
    with pytest.raises(dsf.NotFound, match="no run"):
        s.run("nope")
    with pytest.raises(dsf.InvalidArgument, match="jobs"):
        dsf.sweep(sweep_file, jobs=0)


def test_transfer_returns_the_exact_optimum_on_tabular_envs(sf_run):
    t = dsf.transfer(sf_run.path, [1.0, 0.0])
    assert t["risk"] == "neutral" and t["episodes"] == 1
    # w = (1, 0): the largest treasure, 23.7, reached in 19 steps at γ 0.99
    assert t["optimal_return"] == pytest.approx(23.7 * 0.99 ** 18, rel=1e-9)
    assert t["return"] <= t["optimal_return"] + 1e-9
    assert t["bias"] == pytest.approx(t["predicted"] - t["return"])
