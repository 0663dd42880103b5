"""A run directory of ``dsf train`` read back, with its policy library.

``load_run(path)`` gives a ``Run``: the resolved config, the summary, the
metrics, the per-task evaluation rows and the CCS as numpy arrays, and for
an outer-loop run the ``Library`` of its last checkpoint, loaded by the C++
library as ``dsf transfer`` loads it (experiments/transfer.h). The files
and their columns are described in docs/design.md §9.
"""

from __future__ import annotations

import csv
import json
import numbers
import os
import tomllib
from typing import Sequence

import numpy as np

from dsf import _dsf


class Library:
    """The policy library of an outer-loop run: (D)GPI over its members.

    An observation is the vector x, or for a tabular environment the state
    index (what ``dsf.make_env`` returns). ``risk`` is a risk operator spec
    (``dsf.risks()``); None means the run's own. A library of SF policies
    takes only the neutral risk and has no quantiles.
    """

    def __init__(self, saved: _dsf.SavedRun):
        self._saved = saved

    def __len__(self) -> int:
        return self._saved.size

    @property
    def tasks(self) -> np.ndarray:
        """[P, d]: the task each member was trained for."""
        return self._saved.tasks

    @property
    def num_quantiles(self) -> int:
        """N, the quantiles per feature (0 for SF policies)."""
        return self._saved.num_quantiles

    @property
    def risk(self) -> str:
        """The run's risk operator."""
        return self._saved.risk

    def psi(self, obs) -> np.ndarray:
        """[P, A, d]: ψ_i(s, a) of every member (the mean of D_i for DSFs)."""
        return self._saved.psi(_obs(obs))

    def quantiles(self, obs):
        """(quantiles [P, A, N, d], tau [P, N+1], tau_hat [P, N]): each
        member's sorted per-feature quantiles of D_i(s, a), at the fractions
        tau_hat within the bins with edges tau (bin k has mass
        tau[k+1] - tau[k])."""
        return self._saved.quantiles(_obs(obs))

    def action_values(self, obs, w: Sequence[float],
                      risk: str | None = None) -> np.ndarray:
        """[P, A]: ψ_i(s, a)ᵀw, or the risk operator of D_i(s, a)ᵀw."""
        return self._saved.action_values(_obs(obs), _task(w), risk)

    def act(self, obs, w: Sequence[float], risk: str | None = None) -> int:
        """The (D)GPI action at s for w: argmax_a max_i of action_values
        (ties to the lowest action, then the lowest policy)."""
        return self._saved.choose(_obs(obs), _task(w), risk)[0]

    def choose(self, obs, w: Sequence[float], risk: str | None = None):
        """(action, policy, value): the (D)GPI choice and the member and
        value attaining it."""
        return self._saved.choose(_obs(obs), _task(w), risk)

    def value(self, obs, w: Sequence[float], risk: str | None = None) -> float:
        """The (D)GPI value of s for w: max_a max_i of action_values."""
        return self._saved.choose(_obs(obs), _task(w), risk)[2]


class Run:
    """A run directory of ``dsf train``.

    Attributes:
        path: the run directory.
        config: the resolved config.toml as a dict.
        summary: summary.json as a dict (None while the run is unfinished).
        metrics: metrics.csv, per key a structured array with the fields
            iteration, step and value (one row per time it was logged).
        eval: eval.csv (outer loops): per column an array, with the task
            columns w_* joined into ``eval["w"]`` [rows, d].
        ccs: ccs.json (outer loops): ``vectors`` and ``weights`` [K, d].
    """

    def __init__(self, path: str):
        self.path = os.fspath(path)
        self._library: Library | None = None
        saved = None
        config_path = os.path.join(self.path, "config.toml")
        if not os.path.isfile(config_path) or _algorithm(config_path) != "single":
            # outer loops (and what is not a run) load as `dsf transfer` does
            saved = _dsf.SavedRun(self.path)
            self._library = Library(saved)
        with open(config_path, "rb") as f:
            self.config: dict = tomllib.load(f)
        self.summary: dict | None = _read_json(self.path, "summary.json")
        self.metrics: dict[str, np.ndarray] = _read_metrics(self.path)
        self.eval: dict[str, np.ndarray] = _read_eval(self.path)
        ccs = _read_json(self.path, "ccs.json") or {}
        self.ccs: dict[str, np.ndarray] = {
            k: np.asarray(ccs.get(k, []), dtype=np.float64)
            for k in ("vectors", "weights")}

    @property
    def library(self) -> Library:
        """The library of the run's last checkpoint (outer loops only)."""
        if self._library is None:
            # the C++ loader says why a single-task run has none
            self._library = Library(_dsf.SavedRun(self.path))
        return self._library

    def evaluate(self, episodes: int = 0) -> dict:
        """The run's evaluation protocol on its library (``dsf eval``):
        expected_return, undiscounted_return, predicted, and the rows as
        eval.csv text under "csv"; episodes 0 = the run's."""
        return self.library._saved.evaluate(episodes)

    def __repr__(self) -> str:
        return f"dsf.Run({self.path!r})"


def load_run(path) -> Run:
    """The run directory that ``dsf train`` (or ``dsf.train``) wrote."""
    return Run(path)


def _obs(obs):
    if isinstance(obs, numbers.Integral):
        return int(obs)
    if isinstance(obs, np.ndarray) and obs.ndim == 0 and \
            np.issubdtype(obs.dtype, np.integer):
        return int(obs)
    return np.asarray(obs, dtype=np.float32)


def _task(w) -> list[float]:
    return [float(v) for v in np.asarray(w, dtype=np.float64).ravel()]


def _algorithm(config_path: str) -> str:
    with open(config_path, "rb") as f:
        return tomllib.load(f).get("algorithm", "single")


def _read_json(run_dir: str, name: str):
    path = os.path.join(run_dir, name)
    if not os.path.isfile(path):
        return None
    with open(path) as f:
        return json.load(f)


def _read_metrics(run_dir: str) -> dict[str, np.ndarray]:
    path = os.path.join(run_dir, "metrics.csv")
    if not os.path.isfile(path):
        return {}
    rows: dict[str, list] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            rows.setdefault(row["key"], []).append(
                (int(row["iteration"]), int(row["step"]), float(row["value"])))
    dtype = [("iteration", np.int64), ("step", np.int64), ("value", np.float64)]
    return {k: np.array(v, dtype=dtype) for k, v in rows.items()}


def _read_eval(run_dir: str) -> dict[str, np.ndarray]:
    path = os.path.join(run_dir, "eval.csv")
    if not os.path.isfile(path):
        return {}
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        table = np.array([[float(x) for x in row] for row in reader])
    table = table.reshape(-1, len(header))
    out: dict[str, np.ndarray] = {}
    w_columns = [i for i, h in enumerate(header) if h.startswith("w_")]
    out["w"] = table[:, w_columns]
    for i, h in enumerate(header):
        if not h.startswith("w_"):
            column = table[:, i]
            out[h] = column.astype(np.int64) if h in (
                "iteration", "task", "episodes") else column
    return out
