"""Tests of python -m dsf.tensorboard (dsf/tensorboard.py).

The event files are read back here without TensorBoard: the TFRecord
framing (8-byte little-endian length, its masked CRC-32C, the data, the
data's masked CRC-32C) is parsed and checked by this file, and each record
decoded with tensorboardX's Event proto. If DSF_BINARY names the built dsf
binary, one test trains two tiny real runs with it and exports them.
"""

import ast
import csv
import math
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tensorboardX.proto import event_pb2

from dsf import tensorboard as tb

REPO = Path(__file__).resolve().parents[2]
START = 1_700_000_000  # config.toml mtime of the hand-made runs

# The shape of a real run directory's files, copied from runs of
# `dsf train` (an outer loop, deep_sea_treasure sfols, and a single run).
CONFIG_OUTER = """\
# Resolved config of run deep_sea_treasure__sfols__tabular_sf_neutral__seed0, written by `dsf train`.
# Re-run it with: dsf train /tmp/r/deep_sea_treasure__sfols__tabular_sf_neutral__seed0/config.toml --overwrite
#
# dsf 0.1.0, commit ab15959c66c6da322797c7d64e37175c6a43214f (clean)

# run directory name; empty = <env>__<learner kind>__<risk>__seed<k> (single) or <env>__<algorithm>__<learner kind>_<risk>__seed<k>
name = ""
seed = 0
env = "deep_sea_treasure"
algorithm = "sfols"
gamma = 0.99
risk = "neutral"

[learner]
kind = "tabular_sf"

[train]
steps = 2000
"""

CONFIG_SINGLE = CONFIG_OUTER.replace('algorithm = "sfols"', 'algorithm = "single"')

SUMMARY = """\
{
  "env": "deep_sea_treasure",
  "name": "deep_sea_treasure__sfols__tabular_sf_neutral__seed0",
  "wall_seconds": 0.021516615000000003
}
"""

# iteration, step, key, value text (MetricsWriter's rows).
OUTER_ROWS = [
    (1, 2000, "eval/expected_return", "4.861415767495857"),
    (1, 2000, "outer/ccs_size", "1"),
    (1, 2000, "time/wall_seconds", "0.004166574"),
    (1, 2000, "eval/eum", "1.1265289452917209"),
    (1, 2000, "morl/hypervolume", "1633.9943335097128"),
    (2, 4000, "eval/expected_return", "5.254935566231453"),
    (2, 4000, "outer/ccs_size", "2"),
    (2, 4000, "time/wall_seconds", "0.013239817000000001"),
    (2, 4000, "eval/eum", "3.552713678800501e-15"),
    (2, 4000, "morl/hypervolume", "1700.25"),
    (3, 6000, "eval/expected_return", "-0.2896922868085629"),
    (3, 6000, "outer/ccs_size", "3"),
    (3, 6000, "time/wall_seconds", "0.5"),
    (3, 6000, "eval/eum", "2"),
    (3, 6000, "morl/hypervolume", "1800"),
]

SINGLE_ROWS = [
    (0, 5000, "eval/return", "2.533359999999999"),
    (0, 5000, "eval/bias", "-0.001206125120011503"),
    (0, 10000, "eval/return", "2.6"),
    (0, 10000, "eval/bias", "-2.4555389932956473e-05"),
    (0, 20000, "train/episodes", "5766"),
    (0, 20000, "eval/return", "2.7"),
    (0, 20000, "eval/bias", "-1.3337158888404588e-07"),
    (0, 20000, "time/wall_seconds", "0.016732182"),
]


def write_metrics(run_dir, rows, header=tb.METRICS_HEADER):
    lines = [header] + [",".join(str(c) for c in row) for row in rows]
    (run_dir / "metrics.csv").write_text("\n".join(lines) + "\n")


def make_run(run_dir, rows, config=CONFIG_OUTER, summary=SUMMARY):
    run_dir.mkdir(parents=True)
    (run_dir / "config.toml").write_text(config)
    write_metrics(run_dir, rows)
    if summary is not None:
        (run_dir / "summary.json").write_text(summary)
    (run_dir / "eval.csv").write_text("iteration,task,w_0,w_1,return\n")
    (run_dir / "log.txt").write_text("run\n")
    os.utime(run_dir / "config.toml", (START, START))
    return run_dir


# --- reading event files -------------------------------------------------


def _crc32c_table():
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
        table.append(c)
    return table


_CRC_TABLE = _crc32c_table()


def masked_crc32c(data):
    crc = 0xFFFFFFFF
    for b in data:
        crc = _CRC_TABLE[(crc ^ b) & 0xFF] ^ (crc >> 8)
    crc ^= 0xFFFFFFFF
    return (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def test_masked_crc32c_known_value():
    # CRC-32C of "123456789" is 0xE3069283 (RFC 3720's check value).
    crc = 0xE3069283
    assert masked_crc32c(b"123456789") == (
        (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF
    )


def read_records(path):
    data = Path(path).read_bytes()
    records = []
    pos = 0
    while pos < len(data):
        assert len(data) - pos >= 12, f"{path}: truncated record header"
        header = data[pos : pos + 8]
        (length,) = struct.unpack("<Q", header)
        (header_crc,) = struct.unpack("<I", data[pos + 8 : pos + 12])
        assert header_crc == masked_crc32c(header), f"{path}: bad length crc"
        body = data[pos + 12 : pos + 12 + length]
        assert len(body) == length, f"{path}: truncated record"
        (body_crc,) = struct.unpack("<I", data[pos + 12 + length : pos + 16 + length])
        assert body_crc == masked_crc32c(body), f"{path}: bad data crc"
        records.append(body)
        pos += 16 + length
    return records


def event_files(logdir):
    return sorted(p for p in Path(logdir).iterdir() if "tfevents" in p.name)


def read_events(logdir):
    files = event_files(logdir)
    assert len(files) == 1, files
    events = [event_pb2.Event.FromString(r) for r in read_records(files[0])]
    assert events[0].file_version == "brain.Event:2"
    return events[1:]


def scalars(events):
    """tag -> [(step, value, wall_time)] in file order."""
    out = {}
    for e in events:
        for v in e.summary.value:
            if v.HasField("simple_value"):
                out.setdefault(v.tag, []).append((e.step, v.simple_value, e.wall_time))
    return out


def texts(events):
    out = {}
    for e in events:
        for v in e.summary.value:
            if v.metadata.plugin_data.plugin_name == "text":
                assert v.tag not in out
                assert e.step == 0
                out[v.tag] = v.tensor.string_val[0].decode("utf-8")
    return out


def f32(text):
    return float(np.float32(float(text)))


def expected_scalars(rows, axis, start=START):
    """What the exporter should write for metrics rows: the value as a
    float32, the step on `axis`, wall time = start + elapsed."""
    seconds = {}
    for it, step, key, value in rows:
        if key == "time/wall_seconds":
            seconds[(it, step)] = float(value)
    out = {}
    elapsed = 0.0
    for it, step, key, value in sorted(
        rows, key=lambda r: r[0] if axis == "iteration" else r[1]
    ):
        elapsed = seconds.get((it, step), elapsed)
        try:
            float(value)
        except ValueError:
            continue
        out.setdefault(key, []).append(
            (it if axis == "iteration" else step, f32(value), start + elapsed)
        )
    return out


def assert_scalars_equal(got, want):
    assert sorted(got) == sorted(want)
    for tag in want:
        assert len(got[tag]) == len(want[tag]), tag
        for (gs, gv, gw), (ws, wv, ww) in zip(got[tag], want[tag]):
            assert gs == ws, tag
            if math.isnan(wv):
                assert math.isnan(gv), tag
            else:
                assert gv == wv, tag
            assert gw == pytest.approx(ww, abs=1e-6), tag


def indented(text):
    return "\n".join("    " + line for line in text.splitlines())


# --- one run ---------------------------------------------------------------


def test_outer_run_scalars_by_iteration_and_texts(tmp_path, capsys):
    run = make_run(
        tmp_path / "deep_sea_treasure__sfols__tabular_sf_neutral__seed0", OUTER_ROWS
    )
    assert tb.main([str(run)]) == 0
    logdir = run / "tensorboard" / run.name
    events = read_events(logdir)
    got = scalars(events)
    assert_scalars_equal(got, expected_scalars(OUTER_ROWS, "iteration"))
    assert [s for s, _, _ in got["eval/eum"]] == [1, 2, 3]
    assert [v for _, v, _ in got["outer/ccs_size"]] == [1.0, 2.0, 3.0]
    assert texts(events) == {
        "config/text_summary": indented(CONFIG_OUTER),
        "summary/text_summary": indented(SUMMARY),
    }
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"[1/1] {logdir}: 15 points, 5 tags, step = iteration"
    assert out[1] == (
        f"1 run written; view with: tensorboard --logdir {run / 'tensorboard'}"
    )


def test_single_run_scalars_by_step_without_summary(tmp_path):
    run = make_run(tmp_path / "single", SINGLE_ROWS, config=CONFIG_SINGLE, summary=None)
    [result] = tb.export(str(run), progress=None)
    assert result.step_axis == "step"
    assert (result.tags, result.points, result.skipped) == (4, 8, 0)
    events = read_events(run / "tensorboard" / "single")
    got = scalars(events)
    assert_scalars_equal(got, expected_scalars(SINGLE_ROWS, "step"))
    assert [s for s, _, _ in got["eval/return"]] == [5000, 10000, 20000]
    # The steps before the run's only time/wall_seconds sit at its start.
    assert [w for _, _, w in got["eval/return"]] == pytest.approx(
        [START, START, START + 0.016732182]
    )
    assert texts(events) == {"config/text_summary": indented(CONFIG_SINGLE)}


@pytest.mark.parametrize(
    "rows, axis, steps",
    [
        (OUTER_ROWS, "step", [2000, 4000, 6000]),
        (OUTER_ROWS, "iteration", [1, 2, 3]),
        (SINGLE_ROWS, "iteration", [0, 0, 0]),
        (SINGLE_ROWS, "step", [5000, 10000, 20000]),
    ],
)
def test_step_axis_option(tmp_path, rows, axis, steps):
    run = make_run(tmp_path / "r", rows)
    out = tmp_path / "logs"
    assert tb.main([str(run), "--out", str(out), "--step-axis", axis]) == 0
    got = scalars(read_events(out / "r"))
    assert_scalars_equal(got, expected_scalars(rows, axis))
    tag = "eval/eum" if rows is OUTER_ROWS else "eval/return"
    assert [s for s, _, _ in got[tag]] == steps


def test_steps_are_written_in_order(tmp_path):
    # Rows out of step order (hand-made) are written sorted by the step
    # axis, keeping file order within a step.
    rows = [(0, 30, "a", "3"), (0, 10, "a", "1"), (0, 20, "a", "2"), (0, 10, "b", "5")]
    run = make_run(tmp_path / "r", rows)
    tb.export(str(run), progress=None)
    events = read_events(run / "tensorboard" / "r")
    points = [
        (e.step, v.tag)
        for e in events
        for v in e.summary.value
        if v.HasField("simple_value")
    ]
    assert points == [(10, "a"), (10, "b"), (20, "a"), (30, "a")]
    assert scalars(events)["a"] == [
        (10, 1.0, START),
        (20, 2.0, START),
        (30, 3.0, START),
    ]


def test_non_numeric_and_empty_values_are_skipped(tmp_path, capsys):
    rows = [
        (1, 0, "eval/a", "1.5"),
        (1, 0, "eval/b", ""),
        (1, 0, "eval/c", "abc"),
        (1, 0, "eval/d", "nan"),
        (1, 0, "eval/e", "inf"),
        (1, 0, "eval/f", "-inf"),
        (2, 0, "eval/a", " 2.5 "),
        (2, 0, "eval/b", "7"),
    ]
    run = make_run(tmp_path / "r", rows)
    [result] = tb.export(str(run))
    assert (result.points, result.skipped, result.tags) == (6, 2, 5)
    got = scalars(read_events(run / "tensorboard" / "r"))
    assert sorted(got) == ["eval/a", "eval/b", "eval/d", "eval/e", "eval/f"]
    assert [(s, v) for s, v, _ in got["eval/a"]] == [(1, 1.5), (2, 2.5)]
    assert [(s, v) for s, v, _ in got["eval/b"]] == [(2, 7.0)]
    assert math.isnan(got["eval/d"][0][1])
    assert got["eval/e"][0][1] == math.inf
    assert got["eval/f"][0][1] == -math.inf
    assert (
        "6 points, 5 tags, step = iteration, 2 non-numeric skipped"
        in capsys.readouterr().out
    )


def test_header_only_metrics_writes_texts(tmp_path):
    run = make_run(tmp_path / "r", [])
    [result] = tb.export(str(run), progress=None)
    assert (result.points, result.tags) == (0, 0)
    events = read_events(run / "tensorboard" / "r")
    assert scalars(events) == {}
    assert set(texts(events)) == {"config/text_summary", "summary/text_summary"}


def test_unterminated_last_line(tmp_path):
    # A last line without its newline that does not parse may be one that
    # dsf is still writing: it is ignored. One that parses is kept.
    run = make_run(tmp_path / "r", OUTER_ROWS[:2])
    with open(run / "metrics.csv", "a") as f:
        f.write("2,4000,eval/expected_ret")
    [result] = tb.export(str(run), progress=None)
    assert result.points == 2
    make_run(tmp_path / "s", OUTER_ROWS[:2])
    with open(tmp_path / "s" / "metrics.csv", "a") as f:
        f.write("2,4000,eval/eum,5")
    [result] = tb.export(str(tmp_path / "s"), progress=None)
    assert result.points == 3


# --- sweeps and trees --------------------------------------------------------


def make_sweep_tree(root):
    sweep = root / "dst_tabular"
    make_run(sweep / "deep_sea_treasure__sfols__tabular_sf_neutral__seed0", OUTER_ROWS)
    make_run(
        sweep / "deep_sea_treasure__wcpi__tabular_sf_neutral__seed0", OUTER_ROWS[:5]
    )
    # What else a sweep directory holds: per-run configs, summary.csv, lock.
    (sweep / "configs").mkdir()
    (
        sweep / "configs" / "deep_sea_treasure__sfols__tabular_sf_neutral__seed0.toml"
    ).write_text(CONFIG_OUTER)
    (sweep / "summary.csv").write_text("run,iteration\n")
    (sweep / "lock").write_text("")
    # A second sweep one level deeper, and a single run beside them.
    make_run(
        root / "group" / "fig5" / "hopper__single__seed1",
        SINGLE_ROWS,
        config=CONFIG_SINGLE,
    )
    # A directory with only one of the two files is not a run.
    (root / "half").mkdir()
    (root / "half" / "config.toml").write_text(CONFIG_OUTER)
    return [
        "dst_tabular/deep_sea_treasure__sfols__tabular_sf_neutral__seed0",
        "dst_tabular/deep_sea_treasure__wcpi__tabular_sf_neutral__seed0",
        "group/fig5/hopper__single__seed1",
    ]


def test_sweep_tree_one_logdir_per_run(tmp_path, capsys):
    root = tmp_path / "runs"
    rels = make_sweep_tree(root)
    assert tb.main([str(root)]) == 0
    logdir = root / "tensorboard"
    written = sorted(
        str(p.parent.relative_to(logdir))
        for p in logdir.rglob("*")
        if "tfevents" in p.name
    )
    assert written == rels
    assert_scalars_equal(
        scalars(read_events(logdir / rels[0])),
        expected_scalars(OUTER_ROWS, "iteration"),
    )
    assert_scalars_equal(
        scalars(read_events(logdir / rels[1])),
        expected_scalars(OUTER_ROWS[:5], "iteration"),
    )
    assert_scalars_equal(
        scalars(read_events(logdir / rels[2])), expected_scalars(SINGLE_ROWS, "step")
    )
    out = capsys.readouterr().out.splitlines()
    assert out == [
        f"[1/3] {logdir / rels[0]}: 15 points, 5 tags, step = iteration",
        f"[2/3] {logdir / rels[1]}: 5 points, 5 tags, step = iteration",
        f"[3/3] {logdir / rels[2]}: 8 points, 4 tags, step = step",
        f"3 runs written; view with: tensorboard --logdir {logdir}",
    ]
    # A second export does not take the default LOGDIR for part of the tree.
    assert tb.find_runs(str(root), exclude=[str(logdir)]) == [
        str(root / r) for r in rels
    ]


def test_out_elsewhere_and_a_sweep_directory_itself(tmp_path):
    root = tmp_path / "runs"
    rels = make_sweep_tree(root)
    out = tmp_path / "tb"
    assert tb.main([str(root / "dst_tabular"), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [Path(r).name for r in rels[:2]]
    assert not (root / "tensorboard").exists()
    assert not (root / "dst_tabular" / "tensorboard").exists()


def test_symlinked_runs_are_found_once(tmp_path):
    root = tmp_path / "runs"
    make_run(root / "a" / "r1", OUTER_ROWS)
    (root / "b").mkdir()
    (root / "b" / "r1").symlink_to(root / "a" / "r1")
    (root / "a" / "loop").symlink_to(root)  # a cycle
    runs = tb.find_runs(str(root))
    assert runs in ([str(root / "a" / "r1")], [str(root / "b" / "r1")])


# --- re-running --------------------------------------------------------------


def test_rerun_replaces_event_files(tmp_path):
    root = tmp_path / "runs"
    rels = make_sweep_tree(root)
    logdir = root / "tensorboard"
    tb.export(str(root), progress=None)
    first = {r: scalars(read_events(logdir / r)) for r in rels}
    # Another file in a run's logdir is left alone.
    (logdir / rels[0] / "notes.txt").write_text("mine")
    tb.export(str(root), progress=None)
    for r in rels:
        assert len(event_files(logdir / r)) == 1
        assert scalars(read_events(logdir / r)) == first[r]
    assert (logdir / rels[0] / "notes.txt").read_text() == "mine"

    # The run goes on: new rows appear once each after the next export.
    run = root / rels[1]
    more = OUTER_ROWS[5:]
    with open(run / "metrics.csv", "a") as f:
        f.write("".join(",".join(map(str, r)) + "\n" for r in more))
    tb.export(str(root), progress=None)
    assert len(event_files(logdir / rels[1])) == 1
    assert_scalars_equal(
        scalars(read_events(logdir / rels[1])),
        expected_scalars(OUTER_ROWS, "iteration"),
    )


def test_rerun_removes_foreign_event_files(tmp_path):
    # Any file TensorBoard would read there (a name with "tfevents") goes,
    # e.g. one from another writer, so no point is shown twice.
    run = make_run(tmp_path / "r", OUTER_ROWS)
    logdir = run / "tensorboard" / "r"
    logdir.mkdir(parents=True)
    (logdir / "events.out.tfevents.1.otherhost").write_bytes(b"")
    (logdir / "x.tfevents.2").write_bytes(b"")
    tb.export(str(run), progress=None)
    assert len(event_files(logdir)) == 1


# --- errors ------------------------------------------------------------------


def run_main_error(capsys, argv):
    with pytest.raises(SystemExit) as e:
        tb.main(argv)
    assert e.value.code == 2
    return capsys.readouterr().err


def test_error_missing_path(tmp_path, capsys):
    err = run_main_error(capsys, [str(tmp_path / "nope")])
    assert f"error: {tmp_path / 'nope'} does not exist" in err


def test_error_not_a_directory(tmp_path, capsys):
    f = tmp_path / "metrics.csv"
    f.write_text(tb.METRICS_HEADER + "\n")
    err = run_main_error(capsys, [str(f)])
    assert f"error: {f} is not a directory" in err


def test_error_no_runs(tmp_path, capsys):
    (tmp_path / "empty" / "sub").mkdir(parents=True)
    (tmp_path / "empty" / "sub" / "config.toml").write_text("")
    err = run_main_error(capsys, [str(tmp_path / "empty")])
    assert "holds no run directories" in err
    assert "config.toml and metrics.csv" in err


def test_error_out_is_a_file(tmp_path, capsys):
    run = make_run(tmp_path / "r", OUTER_ROWS)
    (tmp_path / "out").write_text("")
    err = run_main_error(capsys, [str(run), "--out", str(tmp_path / "out")])
    assert "exists and is not a directory" in err


def test_error_bad_step_axis(tmp_path, capsys):
    run = make_run(tmp_path / "r", OUTER_ROWS)
    run_main_error(capsys, [str(run), "--step-axis", "time"])
    with pytest.raises(tb.ExportError, match="step axis 'time'"):
        tb.export(str(run), step_axis="time", progress=None)


@pytest.mark.parametrize(
    "text, line, message",
    [
        (
            "iteration,step,value\n1,0,3\n",
            1,
            "header is 'iteration,step,value', expected 'iteration,step,key,value'",
        ),
        (
            "iteration,step,key,value\n1,0,eval/a,1\n1,0,eval/b\n",
            3,
            "3 fields, expected 4",
        ),
        ("iteration,step,key,value\n1,0,eval/a,1,2\n", 2, "5 fields, expected 4"),
        (
            "iteration,step,key,value\n1,0,eval/a,1\n\nx,0,eval/a,1\n",
            4,
            "iteration 'x' is not an integer",
        ),
        (
            "iteration,step,key,value\n1,1.5,eval/a,1\n",
            2,
            "step '1.5' is not an integer",
        ),
        ("iteration,step,key,value\n1,,eval/a,1\n", 2, "step '' is not an integer"),
        ("iteration,step,key,value\n1,0,,1\n", 2, "empty key"),
    ],
)
def test_error_malformed_metrics_names_file_and_line(
    tmp_path, capsys, text, line, message
):
    run = make_run(tmp_path / "r", [])
    (run / "metrics.csv").write_text(text)
    err = run_main_error(capsys, [str(run)])
    assert f"{run / 'metrics.csv'}:{line}: {message}" in err
    assert not list(tmp_path.rglob("*tfevents*"))


def test_malformed_run_does_not_stop_the_others(tmp_path, capsys):
    root = tmp_path / "runs"
    rels = make_sweep_tree(root)
    logdir = root / "tensorboard"
    tb.export(str(root), progress=None)
    before = (logdir / rels[1] / event_files(logdir / rels[1])[0].name).read_bytes()
    bad = root / rels[1] / "metrics.csv"
    with open(bad, "a") as f:
        f.write("4,8000,eval/eum\n")
    err = run_main_error(capsys, [str(root)])
    assert "1 of 3 runs not exported" in err
    assert f"{bad}:7: 3 fields, expected 4" in err  # header + 5 rows, then it
    # The good runs are written, the bad one keeps its previous export.
    assert_scalars_equal(
        scalars(read_events(logdir / rels[0])),
        expected_scalars(OUTER_ROWS, "iteration"),
    )
    assert_scalars_equal(
        scalars(read_events(logdir / rels[2])), expected_scalars(SINGLE_ROWS, "step")
    )
    assert event_files(logdir / rels[1])[0].read_bytes() == before


def test_python_dash_m_exit_status(tmp_path):
    # The module as a command, in a fresh interpreter finding the same dsf.
    env = dict(
        os.environ,
        PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(tb.__file__))),
    )
    run = make_run(tmp_path / "r", OUTER_ROWS)
    ok = subprocess.run(
        [sys.executable, "-m", "dsf.tensorboard", str(run)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ok.returncode == 0, ok.stderr
    assert "1 run written" in ok.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "dsf.tensorboard", str(tmp_path / "nope")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2
    assert "does not exist" in bad.stderr


def test_module_imports_no_compiled_extension():
    # dsf/tensorboard.py imports only the standard library and, lazily,
    # tensorboardX: never dsf itself or its extension.
    tree = ast.parse(Path(tb.__file__).read_text())
    modules = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "relative import"
            modules.add(node.module.split(".")[0])
    assert modules <= {
        "__future__",
        "argparse",
        "dataclasses",
        "os",
        "sys",
        "typing",
        "tensorboardX",
    }


# --- a real run (DSF_BINARY) ---------------------------------------------------


def read_metrics_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["iteration", "step", "key", "value"]
    return [(int(a), int(b), k, v) for a, b, k, v in rows[1:]]


@pytest.mark.skipif(not os.environ.get("DSF_BINARY"), reason="DSF_BINARY not set")
def test_real_runs_from_dsf_binary(tmp_path):
    binary = os.environ["DSF_BINARY"]
    runs = tmp_path / "runs"

    def train(config, *sets):
        args = [binary, "train", str(REPO / "configs" / config), "--out", str(runs)]
        for s in sets:
            args += ["--set", s]
        done = subprocess.run(args, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr

    train(
        "dst_tabular_sf.toml",
        "train.steps=2000",
        "eval.eval_every=500",
        "train.log_every=1000",
    )
    train(
        "dst_sfols.toml",
        "train.steps=500",
        "train.log_every=500",
        "ols.max_iterations=2",
        "eval.test_tasks=4",
    )
    run_dirs = sorted(p for p in runs.iterdir() if p.is_dir())
    assert len(run_dirs) == 2
    results = {Path(r.run_dir).name: r for r in tb.export(str(runs), progress=None)}
    assert sorted(results) == sorted(p.name for p in run_dirs)
    for run in run_dirs:
        rows = read_metrics_csv(run / "metrics.csv")
        single = all(it == 0 for it, _, _, _ in rows)
        axis = "step" if single else "iteration"
        assert results[run.name].step_axis == axis
        assert ('algorithm = "single"' in (run / "config.toml").read_text()) == single
        events = read_events(runs / "tensorboard" / run.name)
        start = os.stat(run / "config.toml").st_mtime
        assert_scalars_equal(scalars(events), expected_scalars(rows, axis, start))
        assert texts(events) == {
            "config/text_summary": indented((run / "config.toml").read_text()),
            "summary/text_summary": indented((run / "summary.json").read_text()),
        }
        tag = "eval/return" if single else "eval/eum"
        steps = [s for s, _, _ in scalars(events)[tag]]
        assert steps == ([500, 1000, 1500, 2000] if single else [1, 2])
