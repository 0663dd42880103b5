"""Export dsf run directories as TensorBoard event files.

    python -m dsf.tensorboard RUN_OR_SWEEP_DIR [--out LOGDIR]
        [--step-axis auto|iteration|step]
    tensorboard --logdir LOGDIR

A run directory is one that holds ``config.toml`` and ``metrics.csv``
(docs/design.md section 9); the given directory is either a run directory
or a folder (a sweep, or any tree of sweeps and runs) searched for them.
Each run gets its own event-file directory ``LOGDIR/<run path relative to
the given directory>/`` (a single run directory: ``LOGDIR/<its name>/``),
so TensorBoard lists the runs by their dsf names. LOGDIR defaults to
``<given dir>/tensorboard/``, which the search skips.

What each run's directory receives:

- one scalar series per metrics.csv key (``eval/eum``,
  ``morl/hypervolume``, ...; the tag is the key), one point per row. The
  step is the ``iteration`` column for the outer loops (sfols, rdsfols,
  wcpi, dgpi_wcpi) and the ``step`` column (environment steps) for
  ``algorithm = single``, whose rows all have iteration 0; ``--step-axis``
  picks one for every run. A row whose value is empty or not a number is
  skipped and counted; ``nan`` and ``inf`` are kept. TensorBoard stores
  scalars as 32-bit floats. The wall time of a point is the config.toml
  modification time (the run's start) plus the run's ``time/wall_seconds``
  at that row, or the latest one before it;
- the resolved ``config.toml`` as text (tag ``config/text_summary``) and,
  once the run has finished, ``summary.json`` (``summary/text_summary``),
  both at step 0, indented so that TensorBoard shows them verbatim.

Re-running replaces a run's event files (every file whose name holds
``tfevents`` in its directory, TensorBoard's own rule) and writes the whole
run again, so a run exported while it trains is brought up to date without
duplicate points (a run deleted since keeps its old directory in LOGDIR:
delete LOGDIR to start afresh). Errors (a path that is not a directory, no runs, a
metrics.csv that is not ``iteration,step,key,value`` rows, named by file
and line) exit with status 2; a malformed run is reported and left as it
was, the others are still written.

This module is pure Python: it needs tensorboardX (imported only when
writing) and never imports the compiled extension.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from typing import Callable, Iterable, Optional, Sequence

METRICS_HEADER = "iteration,step,key,value"
STEP_AXES = ("auto", "iteration", "step")
DEFAULT_LOGDIR_NAME = "tensorboard"
_WALL_SECONDS_KEY = "time/wall_seconds"


class ExportError(Exception):
    """A path, run or metrics.csv that cannot be exported; the message says
    which and why."""


@dataclasses.dataclass(frozen=True)
class Point:
    """One metrics.csv row whose value is a number."""

    iteration: int
    step: int
    key: str
    value: float
    elapsed: float  # the run's time/wall_seconds at this row (0 before any)


@dataclasses.dataclass(frozen=True)
class Metrics:
    points: list  # list[Point], in file order
    skipped: int  # rows whose value was empty or not a number


@dataclasses.dataclass(frozen=True)
class ExportedRun:
    run_dir: str
    logdir: str
    step_axis: str  # "iteration" or "step"
    tags: int
    points: int
    skipped: int


def is_run_dir(path: str) -> bool:
    return os.path.isfile(os.path.join(path, "config.toml")) and os.path.isfile(
        os.path.join(path, "metrics.csv")
    )


def find_runs(root: str, exclude: Iterable[str] = ()) -> list:
    """Run directories at or under `root`, sorted by path. The search does
    not go into a run directory, into `exclude` (e.g. the LOGDIR) or into a
    directory it has already seen through a symbolic link."""
    excluded = {os.path.realpath(p) for p in exclude}
    if is_run_dir(root):
        return [root]
    runs = []
    seen = set()
    for dirpath, dirnames, _ in os.walk(root, followlinks=True):
        real = os.path.realpath(dirpath)
        if real in seen or real in excluded:
            dirnames[:] = []
            continue
        seen.add(real)
        if dirpath != root and is_run_dir(dirpath):
            runs.append(dirpath)
            dirnames[:] = []
            continue
        dirnames[:] = sorted(
            d
            for d in dirnames
            if os.path.realpath(os.path.join(dirpath, d)) not in excluded
        )
    return sorted(runs)


def _parse_int(text: str, what: str, where: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ExportError(f"{where}: {what} {text!r} is not an integer") from None


def read_metrics(path: str) -> Metrics:
    """Parses metrics.csv (MetricsWriter's long format: a header
    ``iteration,step,key,value``, then one row per value). Raises
    ExportError naming the file and line for anything else. A last line
    without its newline that does not parse is taken for one still being
    written and ignored."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as e:
        raise ExportError(f"cannot read {path}: {e}") from None
    lines = text.split("\n")
    unterminated = lines.pop() if lines else ""
    rows = [(i + 1, line, False) for i, line in enumerate(lines)]
    if unterminated:
        rows.append((len(lines) + 1, unterminated, True))
    if not rows:
        return Metrics(points=[], skipped=0)
    header = rows[0][1].rstrip("\r")
    if header != METRICS_HEADER:
        raise ExportError(
            f"{path}:1: header is {header!r}, expected {METRICS_HEADER!r}"
        )
    parsed = []  # (iteration, step, key, value text)
    for number, line, partial in rows[1:]:
        line = line.rstrip("\r")
        if not line.strip():
            continue
        where = f"{path}:{number}"
        try:
            fields = line.split(",")
            if len(fields) != 4:
                raise ExportError(
                    f"{where}: {len(fields)} fields, expected 4 "
                    f"({METRICS_HEADER}): {line!r}"
                )
            iteration = _parse_int(fields[0], "iteration", where)
            step = _parse_int(fields[1], "step", where)
            key = fields[2].strip()
            if not key:
                raise ExportError(f"{where}: empty key")
        except ExportError:
            if partial:
                break
            raise
        parsed.append((iteration, step, key, fields[3].strip()))

    # Elapsed time of each (iteration, step) group: its own
    # time/wall_seconds, else the latest one before it.
    group_seconds = {}
    for iteration, step, key, value in parsed:
        if key == _WALL_SECONDS_KEY:
            seconds = _number(value)
            if seconds is not None and seconds == seconds:
                group_seconds[(iteration, step)] = seconds
    points = []
    skipped = 0
    elapsed = 0.0
    for iteration, step, key, value_text in parsed:
        elapsed = group_seconds.get((iteration, step), elapsed)
        value = _number(value_text)
        if value is None:
            skipped += 1
            continue
        points.append(Point(iteration, step, key, value, elapsed))
    return Metrics(points=points, skipped=skipped)


def _number(text: str) -> Optional[float]:
    if not text:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def resolve_step_axis(metrics: Metrics, step_axis: str) -> str:
    """ "iteration" or "step": `step_axis` unless "auto", which picks
    "iteration" when a row has a nonzero iteration (an outer loop) and
    "step" otherwise (algorithm = single writes iteration 0)."""
    if step_axis not in STEP_AXES:
        raise ExportError(
            f"step axis {step_axis!r}: expected one of {', '.join(STEP_AXES)}"
        )
    if step_axis != "auto":
        return step_axis
    return "iteration" if any(p.iteration != 0 for p in metrics.points) else "step"


def _as_markdown_code(text: str) -> str:
    # TensorBoard renders text summaries as Markdown; indented lines are a
    # code block, shown verbatim in every Markdown dialect.
    return "\n".join("    " + line for line in text.splitlines())


def _read_text(path: str) -> Optional[str]:
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as e:
        raise ExportError(f"cannot read {path}: {e}") from None


def remove_event_files(logdir: str) -> int:
    """Deletes the event files directly in `logdir` (names holding
    "tfevents", the files TensorBoard reads); returns how many."""
    removed = 0
    try:
        names = os.listdir(logdir)
    except FileNotFoundError:
        return 0
    for name in names:
        path = os.path.join(logdir, name)
        if "tfevents" in name and os.path.isfile(path) and not os.path.islink(path):
            os.remove(path)
            removed += 1
    return removed


def export_run(run_dir: str, logdir: str, step_axis: str = "auto") -> ExportedRun:
    """Writes one run's event file into `logdir`, replacing the event files
    there. Reads and checks everything before it touches `logdir`."""
    metrics = read_metrics(os.path.join(run_dir, "metrics.csv"))
    axis = resolve_step_axis(metrics, step_axis)
    config_path = os.path.join(run_dir, "config.toml")
    config = _read_text(config_path)
    summary = _read_text(os.path.join(run_dir, "summary.json"))
    try:
        start = os.stat(config_path).st_mtime
    except OSError as e:
        raise ExportError(f"cannot read {config_path}: {e}") from None
    if os.path.exists(logdir) and not os.path.isdir(logdir):
        raise ExportError(f"{logdir} exists and is not a directory")

    # tensorboardX's synchronous writer (SummaryWriter's background queue
    # costs about 0.3 ms a point); imported here to keep --help cheap.
    from tensorboardX.event_file_writer import EventsWriter
    from tensorboardX.proto.event_pb2 import Event
    from tensorboardX.proto.summary_pb2 import Summary
    from tensorboardX.summary import text

    def step_of(p: Point) -> int:
        return p.iteration if axis == "iteration" else p.step

    points = sorted(metrics.points, key=step_of)  # stable: file order within a step
    remove_event_files(logdir)
    os.makedirs(logdir, exist_ok=True)
    writer = EventsWriter(os.path.join(logdir, "events"))
    try:
        for tag, body in (("config", config), ("summary", summary)):
            if body is not None:
                writer.write_event(
                    Event(
                        wall_time=start,
                        step=0,
                        summary=text(tag, _as_markdown_code(body)),
                    )
                )
        # One event per (step, wall time), holding each of its tags once.
        event = None
        tags = set()
        for p in points:
            step, wall_time = step_of(p), start + p.elapsed
            if (
                event is None
                or (event.step, event.wall_time) != (step, wall_time)
                or p.key in tags
            ):
                if event is not None:
                    writer.write_event(event)
                event = Event(wall_time=wall_time, step=step, summary=Summary())
                tags = set()
            event.summary.value.add(tag=p.key, simple_value=p.value)
            tags.add(p.key)
        if event is not None:
            writer.write_event(event)
    finally:
        writer.close()
    return ExportedRun(
        run_dir=run_dir,
        logdir=logdir,
        step_axis=axis,
        tags=len({p.key for p in points}),
        points=len(points),
        skipped=metrics.skipped,
    )


def default_logdir(root: str) -> str:
    return os.path.join(root, DEFAULT_LOGDIR_NAME)


def run_logdir(root: str, run_dir: str, logdir: str) -> str:
    """LOGDIR/<run path relative to root>; LOGDIR/<name> for root itself."""
    if os.path.realpath(run_dir) == os.path.realpath(root):
        rel = os.path.basename(os.path.abspath(root))
    else:
        rel = os.path.relpath(run_dir, root)
    return os.path.join(logdir, rel)


def export(
    root: str,
    out: Optional[str] = None,
    step_axis: str = "auto",
    progress: Optional[Callable[[str], None]] = print,
) -> list:
    """Exports every run at or under `root` into `out` (default
    ``<root>/tensorboard``), calling `progress` with one line per run.
    Returns the ExportedRun list. Raises ExportError when `root` is not a
    directory or holds no runs, and, after writing the other runs, when
    some runs could not be exported (naming each)."""
    if not os.path.exists(root):
        raise ExportError(f"{root} does not exist")
    if not os.path.isdir(root):
        raise ExportError(f"{root} is not a directory")
    if step_axis not in STEP_AXES:
        raise ExportError(
            f"step axis {step_axis!r}: expected one of {', '.join(STEP_AXES)}"
        )
    logdir = out if out is not None else default_logdir(root)
    if os.path.exists(logdir) and not os.path.isdir(logdir):
        raise ExportError(f"output {logdir} exists and is not a directory")
    if os.path.isdir(logdir) and is_run_dir(logdir):
        raise ExportError(
            f"output {logdir} is a run directory; choose another with --out"
        )
    runs = find_runs(root, exclude=[logdir])
    if not runs:
        raise ExportError(
            f"{root} holds no run directories (a run directory has "
            "config.toml and metrics.csv)"
        )
    exported = []
    failures = []
    for i, run_dir in enumerate(runs):
        target = run_logdir(root, run_dir, logdir)
        try:
            result = export_run(run_dir, target, step_axis)
        except ExportError as e:
            failures.append(str(e))
            if progress is not None:
                progress(f"[{i + 1}/{len(runs)}] {run_dir}: not exported: {e}")
            continue
        exported.append(result)
        if progress is not None:
            skipped = (
                f", {result.skipped} non-numeric skipped" if result.skipped else ""
            )
            progress(
                f"[{i + 1}/{len(runs)}] {target}: {result.points} points, "
                f"{result.tags} tags, step = {result.step_axis}{skipped}"
            )
    if failures:
        raise ExportError(
            f"{len(failures)} of {len(runs)} runs not exported:\n  "
            + "\n  ".join(failures)
        )
    return exported


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dsf.tensorboard",
        description=(
            "Write the metrics of a dsf run directory, or of every run under "
            "a sweep directory, as TensorBoard event files: one scalar per "
            "metrics.csv key, config.toml and summary.json as text. "
            "Re-running replaces each run's event files."
        ),
        epilog="Then: tensorboard --logdir LOGDIR",
    )
    parser.add_argument("dir", metavar="RUN_OR_SWEEP_DIR")
    parser.add_argument(
        "--out",
        metavar="LOGDIR",
        help="where the event files go, one directory per run "
        "(default: RUN_OR_SWEEP_DIR/tensorboard)",
    )
    parser.add_argument(
        "--step-axis",
        choices=STEP_AXES,
        default="auto",
        help="TensorBoard step of each point: the iteration column, the "
        "step column (environment steps), or auto: iteration for the "
        "outer loops, step for algorithm = single (default)",
    )
    args = parser.parse_args(argv)
    try:
        exported = export(
            args.dir,
            args.out,
            args.step_axis,
            progress=lambda line: print(line, flush=True),
        )
    except ExportError as e:
        print(f"{parser.prog}: error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    logdir = args.out if args.out is not None else default_logdir(args.dir)
    runs = "run" if len(exported) == 1 else "runs"
    print(f"{len(exported)} {runs} written; view with: tensorboard --logdir {logdir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
