"""``dsf.train``, ``dsf.sweep`` and ``dsf.transfer``: the CLI's commands.

Training runs the ``dsf`` binary that ships with the package (bin/dsf) as a
child process, the same code and the same files as ``dsf train`` and
``dsf sweep`` on the command line, with its progress lines passed through
to ``sys.stdout``. The config is validated in this process first, so a bad
config raises the dsf.Error subclass of its failure with the CLI's message
before anything starts. Ctrl-C stops the child; a killed outer-loop run
resumes from its checkpoint (``dsf.train(resume=run.path)``).
"""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from typing import Any, Mapping, Sequence

import numpy as np

from dsf import _dsf
from dsf._errors import Internal, InvalidArgument, NotFound
from dsf.run import Run, load_run


def learners() -> list[dict]:
    """The learner kinds (``dsf learners``)."""
    return _dsf.learners()


def risks() -> str:
    """The risk operators and their specs (``dsf risks``)."""
    return _dsf.risk_help()


def train(config: str | os.PathLike | Mapping[str, Any] | None = None, *,
          overrides: Mapping[str, Any] | Sequence[str] | None = None,
          out: str | os.PathLike | None = None, overwrite: bool = False,
          progress: bool = True, resume: str | os.PathLike | None = None
          ) -> Run:
    """Runs a config as ``dsf train`` does and returns the run.

    Args:
        config: a config file (configs/), or a dict of config keys (nested
            sections or dotted keys, e.g. ``{"env": "deep_sea_treasure",
            "algorithm": "sfols", "learner": {"kind": "exact"}}``) over the
            defaults (``dsf config`` lists every key).
        overrides: ``--set`` assignments, as a dict {"train.steps": 2000} or
            a list of "key=value" strings.
        out: the folder of the run directory (``--out``).
        overwrite: replace an earlier run of the same name.
        progress: print the run's progress lines.
        resume: a run directory to continue from its checkpoint (no config,
            overrides, out or overwrite with it).
    """
    style = _progress_style(progress)
    if resume is not None:
        if config is not None or overrides or out is not None or overwrite:
            raise InvalidArgument(
                "resume takes no config, overrides, out or overwrite: the "
                "run continues with the config.toml in its directory")
        resume = os.fspath(resume)
        _run_child(["train", "--resume", resume, "--progress", style])
        return load_run(resume)
    if config is None:
        raise InvalidArgument(
            "train needs a config file (see configs/) or a dict of config "
            "keys, or resume=RUN_DIR")
    sets = _assignments(overrides)
    with tempfile.TemporaryDirectory(prefix="dsf-config-") as tmp:
        if isinstance(config, Mapping):
            path = os.path.join(tmp, "config.toml")
            open(path, "w").close()  # the defaults, then the dict's keys
            sets = _assignments(config) + sets
        else:
            path = os.fspath(config)
        out_dir = "" if out is None else os.fspath(out)
        checked = _dsf.check_config(path, sets, out_dir)
        args = ["train", path, "--progress", style]
        for s in sets:
            args += ["--set", s]
        if out_dir:
            args += ["--out", out_dir]
        if overwrite:
            args.append("--overwrite")
        _run_child(args)
    return load_run(checked["run_dir"])


class Sweep:
    """The folder of a sweep: its runs (in expansion order) and summary.csv
    as columns of strings (``summary[column]``)."""

    def __init__(self, directory: str, names: Sequence[str]):
        self.path = directory
        self.names = list(names)
        self.summary: dict[str, list[str]] = {}
        path = os.path.join(directory, "summary.csv")
        if os.path.isfile(path):
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
            if rows:
                self.summary = {h: [r[i] for r in rows[1:]]
                                for i, h in enumerate(rows[0])}

    def run(self, name: str) -> Run:
        """One run of the sweep, by its name."""
        if name not in self.names:
            raise NotFound(f"no run '{name}' in the sweep {self.path}; its "
                           f"runs are {', '.join(self.names)}")
        return load_run(os.path.join(self.path, name))

    def __repr__(self) -> str:
        return f"dsf.Sweep({self.path!r}, {len(self.names)} runs)"


def sweep(path: str | os.PathLike, *, out: str | os.PathLike | None = None,
          jobs: int | None = None, progress: bool = True) -> Sweep:
    """Runs a sweep file as ``dsf sweep`` does (finished runs are skipped,
    killed ones resume) and returns the sweep. jobs None = the sweep
    file's ``jobs`` key (1 without it)."""
    path = os.fspath(path)
    out_dir = "" if out is None else os.fspath(out)
    plan = _dsf.check_sweep(path, out_dir)
    if jobs is not None and (not isinstance(jobs, int) or jobs < 1):
        raise InvalidArgument(f"jobs {jobs!r}: must be an integer >= 1")
    args = ["sweep", path, "--progress", _progress_style(progress)]
    if jobs is not None:
        args += ["--jobs", str(jobs)]
    if out_dir:
        args += ["--out", out_dir]
    _run_child(args)
    return Sweep(plan["dir"], plan["runs"])


def transfer(run: Run | str | os.PathLike, w: Sequence[float], *,
             risk: str | None = None, episodes: int = 0,
             seed: int | None = None) -> dict:
    """Zero-shot transfer (``dsf transfer``): greedy (D)GPI episodes of the
    run's library on the task w. Returns w, risk, seed, episodes, the
    predicted value v̂(s0), the realised return, the bias, the discounted
    and undiscounted feature returns and, for tabular environments, the
    exact optimal_return (else None). episodes 0 = the run's eval.episodes;
    seed None = the run's seed."""
    if not isinstance(run, Run):
        run = load_run(run)
    w = [float(v) for v in np.asarray(w, dtype=np.float64).ravel()]
    return run.library._saved.transfer(w, risk, episodes, seed)


def _binary() -> str:
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "bin",
                        "dsf")
    if os.path.exists(here):
        return here
    found = shutil.which("dsf")
    if found:
        return found
    raise NotFound(f"the dsf binary is missing: expected {here} (installed "
                   "with the package) or `dsf` on PATH")


def _progress_style(progress: bool) -> str:
    if not progress:
        return "none"
    return "tty" if _stdout_is_terminal() else "plain"


def _assignments(values) -> list[str]:
    """key=value strings from a dict (nested sections allowed) or a list."""
    if values is None:
        return []
    if isinstance(values, str):
        raise InvalidArgument(
            f"overrides: give a dict or a list of 'key=value' strings, not "
            f"the string {values!r}")
    if not isinstance(values, Mapping):
        if not isinstance(values, (list, tuple)):
            raise InvalidArgument(
                f"overrides: give a dict or a list of 'key=value' strings, "
                f"not {type(values).__name__}")
        return [str(v) for v in values]
    out: list[str] = []

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, Mapping):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        else:
            out.append(f"{prefix}={_value_text(value)}")

    walk("", values)
    return out


def _value_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_value_text(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _run_child(args: list[str]) -> None:
    """Runs bin/dsf with args. Its progress goes straight to the terminal
    when sys.stdout is one, else line by line through sys.stdout (a
    notebook's). Exit 2 raises InvalidArgument, any other failure Internal,
    with the message the child printed after "error: "."""
    direct = _stdout_is_terminal()
    child = subprocess.Popen([_binary()] + args,
                             stdout=None if direct else subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, bufsize=1)
    errors: list[str] = []

    def collect() -> None:
        for line in child.stderr:
            errors.append(line)
            if not line.startswith("error: "):
                sys.stderr.write(line)

    reader = threading.Thread(target=collect, daemon=True)
    reader.start()
    try:
        if not direct:
            for line in child.stdout:
                sys.stdout.write(line)
                sys.stdout.flush()
        child.wait()
    except KeyboardInterrupt:
        child.send_signal(signal.SIGINT)
        child.wait()
        raise
    reader.join()
    if child.returncode == 0:
        return
    message = "".join(e[len("error: "):] for e in errors
                      if e.startswith("error: ")).strip()
    if not message:
        message = (f"dsf {args[0]} exited with status {child.returncode}"
                   + (": " + "".join(errors).strip() if errors else ""))
    raise (InvalidArgument if child.returncode == 2 else Internal)(message)


def _stdout_is_terminal() -> bool:
    try:
        return sys.stdout.isatty() and sys.stdout.fileno() == 1
    except (AttributeError, OSError, ValueError):
        return False
