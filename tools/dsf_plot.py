#!/usr/bin/env python3
"""Figures from dsf run directories (docs/design.md §8): `dsf plot` runs this.

    dsf_plot.py RUN_OR_SWEEP_DIR... --out FILE.png [--kind KIND] [--title T]

Every argument is a run directory (config.toml + metrics.csv, as `dsf train`
writes) or a folder holding run directories at any depth (a sweep). Only
outer-loop runs are plotted: they have one evaluation per iteration.

Kinds (one subplot per environment, one line per group, seeds pooled):
  return     expected return per iteration, mean ± std over seeds, one line
             per algorithm (the paper's Fig. 2)
  risk       the same, one line per risk operator (Fig. 3 and 5)
  fractions  the same, one line per quantile-fraction kind (Fig. 4)
  bias       mean bias per iteration (predicted − realised), mean ± std
             over seeds, one line per algorithm and learner, with the
             seeds' mean 10th and 90th percentiles over test tasks dotted;
             SF learners dashed, DSF solid
  front      one run per panel: its CCS value vectors (ccs.json) as a 2-D
             scatter, or every pair of objectives for d > 2, with the true
             front where it is known (true_front.json) and the run's last
             MORL metrics (hypervolume, sparsity, IGD, utility loss)

With several seeds each seed's own line is drawn thin beside the mean; the
legend says what the band is.

Where groups would merge runs that differ in more than their seed (two
learners under one algorithm, say), the label names what differs.

A run that stopped before the longest run of its group (OLS ends when its
queue is empty) keeps its last value: its library does not change after
the loop ends.

Exit status: 0 written; 2 a user error (message on stderr starting with
"error: "); 1 an internal failure.
"""

import argparse
import csv
import math
import os
import sys
import textwrap

KINDS = ("return", "bias", "risk", "fractions", "front")
ALGORITHM_ORDER = ("sfols", "rdsfols", "wcpi", "dgpi_wcpi")
FRACTION_ORDER = ("fixed", "sampled", "proposed")
SF_LEARNERS = ("exact", "tabular_sf", "sfdqn")
# Figure geometry: inches per subplot at DPI; a figure of C columns and R
# rows is exactly (C·WIDTH·DPI) × (R·HEIGHT·DPI) pixels.
WIDTH, HEIGHT, DPI, MAX_COLUMNS = 6.4, 4.4, 150, 3


class UserError(Exception):
    pass


# ---------------------------------------------------------------- reading


def read_toml(path):
    """config.toml as nested dicts (tomllib, or the flat subset dsf writes)."""
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        tomllib = None
    if tomllib is not None:
        with open(path, "rb") as f:
            try:
                return tomllib.load(f)
            except tomllib.TOMLDecodeError as e:
                raise UserError(f"{path}: {e}")
            except UnicodeDecodeError as e:
                raise UserError(f"{path}: not UTF-8 text (byte at offset "
                                f"{e.start}); the file is damaged") from None
    # `key = value` lines under [a.b] headers, which is all WriteToml emits
    root, table = {}, None
    table = root
    for line in utf8_lines(path):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("["):
            table = root
            for part in line.strip("[]").split("."):
                table = table.setdefault(part, {})
            continue
        key, _, value = line.partition("=")
        value = value.strip()
        if value.startswith('"'):
            value = value.strip('"')
        else:
            try:
                value = float(value) if any(c in value for c in ".e") else int(value)
            except ValueError:
                pass
        table[key.strip()] = value
    return root


def read_metrics(path):
    """metrics.csv (iteration,step,key,value) as {key: {iteration: value}}."""
    metrics = {}
    reader = csv.reader(utf8_lines(path))
    try:
        header = next(reader, None)
        if header != ["iteration", "step", "key", "value"]:
            raise UserError(f"{path}: not a dsf metrics file (header {header})")
        for row in reader:
            if len(row) != 4:
                continue  # a line cut by a kill
            try:
                iteration, value = int(row[0]), float(row[3])
            except ValueError:
                continue
            metrics.setdefault(row[2], {})[iteration] = value
    except csv.Error as e:
        raise UserError(f"{path}:{reader.line_num}: not a dsf metrics file ({e})")
    return metrics


def utf8_lines(path):
    """The lines of a text file; a line that is not UTF-8 is a UserError
    naming the file and line (a damaged or foreign file, not a traceback)."""
    with open(path, "rb") as f:
        for number, raw in enumerate(f, start=1):
            try:
                yield raw.decode("utf-8")
            except UnicodeDecodeError as e:
                raise UserError(
                    f"{path}:{number}: not UTF-8 text (byte 0x{raw[e.start]:02x} "
                    f"at column {e.start + 1}); the file is damaged or not "
                    f"written by dsf") from None


def is_run_dir(path):
    return all(os.path.isfile(os.path.join(path, f))
               for f in ("config.toml", "metrics.csv"))


def find_runs(paths):
    """Run directories named by or under each path, each once, in order."""
    found, seen = [], set()
    for path in paths:
        if not os.path.isdir(path):
            raise UserError(f"'{path}' is not a directory; pass run "
                            "directories or folders that hold them")
        candidates = []
        if is_run_dir(path):
            candidates.append(path)
        else:
            for root, dirs, _ in os.walk(path):
                dirs.sort()
                dirs[:] = [d for d in dirs if d != "checkpoint"]
                if is_run_dir(root):
                    candidates.append(root)
                    dirs[:] = []
        if not candidates:
            raise UserError(f"'{path}' holds no run directory (a folder with "
                            "config.toml and metrics.csv, written by "
                            "`dsf train`)")
        for c in candidates:
            real = os.path.realpath(c)
            if real not in seen:
                seen.add(real)
                found.append(c)
    return found


def learner_fractions(config):
    learner = config.get("learner", {})
    kind = learner.get("kind", "")
    fractions = learner.get(kind, {}).get("fractions") if isinstance(
        learner.get(kind), dict) else None
    if fractions:
        return str(fractions)
    if kind == "tabular_dsf":
        return "fixed"  # tabular DSF: the midpoints (2k+1)/2N
    return "none (SF)"


def load_run(path):
    config = read_toml(os.path.join(path, "config.toml"))
    metrics = read_metrics(os.path.join(path, "metrics.csv"))
    learner = config.get("learner", {}).get("kind", "?")
    return {
        "path": path,
        "env": str(config.get("env", "?")),
        "algorithm": str(config.get("algorithm", "?")),
        "learner": learner,
        "risk": str(config.get("risk", "neutral")),
        "fractions": learner_fractions(config),
        "value_source": str(config.get("value_source", "")),
        "steps": int(config.get("train", {}).get("steps", 0)),
        "seed": config.get("seed", 0),
        "family": "SF" if learner in SF_LEARNERS else "DSF",
        "metrics": metrics,
    }


# ---------------------------------------------------------------- grouping

PRIMARY = {"return": "algorithm", "risk": "risk", "fractions": "fractions",
           "bias": "learner"}
SECONDARY = ("algorithm", "learner", "risk", "fractions", "value_source",
             "steps")


def order_key(kind, label_parts):
    first = label_parts[0]
    table = {"return": ALGORITHM_ORDER, "bias": ALGORITHM_ORDER,
             "fractions": FRACTION_ORDER}.get(kind, ())
    rank = table.index(first) if first in table else len(table)
    return (rank, label_parts)


def group_runs(runs, kind):
    """{env: [(label, family, [runs])]} with labels that tell groups apart."""
    primary = PRIMARY[kind]
    # add attributes, in SECONDARY's order, until the runs of each group
    # differ only by seed; the bias figure always names the algorithm
    key = [primary] + (["algorithm"] if kind == "bias" else [])
    while True:
        values = {}
        for r in runs:
            group = (r["env"],) + tuple(r[a] for a in key)
            for attribute in SECONDARY:
                values.setdefault((group, attribute), set()).add(r[attribute])
        varying = [a for a in SECONDARY if a not in key and any(
            len(v) > 1 for (g, b), v in values.items() if b == a)]
        if not varying:
            break
        key.append(varying[0])
    extra = key[1:]
    groups = {}
    for r in runs:
        parts = tuple(str(r[a]) if a != "steps" else f"{r[a]:,} steps"
                      for a in [primary] + extra)
        if kind == "bias":
            parts = parts[1:] + parts[:1]  # algorithm first, learner last
        groups.setdefault(r["env"], {}).setdefault(parts, []).append(r)
    out = {}
    for env in sorted(groups):
        entries = sorted(groups[env].items(),
                         key=lambda item: order_key(kind, item[0]))
        out[env] = [(" · ".join(parts), members[0]["family"], members)
                    for parts, members in entries]
    return out


# ---------------------------------------------------------------- series


def series(run, key, last):
    """The run's value per iteration 1..last, the last value carried on."""
    values = run["metrics"].get(key, {})
    out, current = [], math.nan
    for k in range(1, last + 1):
        current = values.get(k, current)
        out.append(current)
    return out


def mean_std(rows):
    columns = list(zip(*rows))
    means, stds = [], []
    for column in columns:
        xs = [x for x in column if not math.isnan(x)]
        if not xs:
            means.append(math.nan)
            stds.append(0.0)
            continue
        m = sum(xs) / len(xs)
        var = sum((x - m) ** 2 for x in xs) / (len(xs) - 1) if len(xs) > 1 else 0
        means.append(m)
        stds.append(math.sqrt(var))
    return means, stds


def last_iteration(run, key):
    iterations = run["metrics"].get(key, {})
    return max(iterations) if iterations else 0


# ---------------------------------------------------------------- figure


def budget_text(members):
    steps = sorted({r["steps"] for g in members for r in g})
    learners = {r["learner"] for g in members for r in g}
    if learners == {"exact"}:
        return "exact learner (no training steps)"
    if len(steps) == 1:
        return f"{steps[0]:,} steps per task"
    return f"{steps[0]:,}–{steps[-1]:,} steps per task"


def import_pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise UserError(
            f"matplotlib is not installed for {sys.executable} ({e}); install "
            "the Debian package python3-matplotlib (tools/setup.sh does), or "
            "point DSF_PYTHON at a python3 that has it")
    return plt


def set_style(plt):
    plt.rcParams.update({
        "font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11,
        "legend.fontsize": 9.5, "figure.titlesize": 13,
        "axes.spines.top": False, "axes.spines.right": False,
    })


def save(fig, plt, out):
    parent = os.path.dirname(os.path.abspath(out))
    os.makedirs(parent, exist_ok=True)
    try:
        fig.savefig(out, dpi=DPI)
    except (ValueError, OSError) as e:
        raise UserError(f"cannot write '{out}': {e}")
    plt.close(fig)


def plot(runs, kind, out, title):
    plt = import_pyplot()

    value_key = "eval/bias_mean" if kind == "bias" else "eval/expected_return"
    plotted = [r for r in runs if r["metrics"].get(value_key)]
    skipped = [r for r in runs if not r["metrics"].get(value_key)]
    if not plotted:
        raise UserError(f"none of the {len(runs)} run(s) has per-iteration "
                        f"evaluations ({value_key} in metrics.csv); plot "
                        "outer-loop runs (sfols, rdsfols, wcpi, dgpi_wcpi)")
    for r in skipped:
        print(f"dsf plot: skipping {r['path']}: no {value_key} (a single-task "
              "run, or no iteration finished yet)", file=sys.stderr)
    groups = group_runs(plotted, kind)

    plt.rcParams.update({
        "font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11,
        "legend.fontsize": 9.5, "figure.titlesize": 13,
        "axes.spines.top": False, "axes.spines.right": False,
    })
    n = len(groups)
    columns = min(n, MAX_COLUMNS)
    rows = math.ceil(n / columns)
    fig, axes = plt.subplots(rows, columns, squeeze=False,
                             figsize=(WIDTH * columns, HEIGHT * rows), dpi=DPI,
                             layout="constrained")
    # one color per label across every subplot
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    labels = []
    for entries in groups.values():
        labels += [label for label, _, _ in entries if label not in labels]
    color_of = {label: cycle[i % len(cycle)] for i, label in enumerate(labels)}
    summary = []
    for index, (env, entries) in enumerate(groups.items()):
        ax = axes[index // columns][index % columns]
        counts = []
        for label, family, members in entries:
            color = color_of[label]
            last = max(last_iteration(r, value_key) for r in members)
            x = list(range(1, last + 1))
            seeds = len(members)
            counts.append(f"{label} ({seeds} seed{'s' if seeds != 1 else ''})")
            per_seed = [series(r, value_key, last) for r in members]
            mean, std = mean_std(per_seed)
            style = "--" if kind == "bias" and family == "SF" else "-"
            text = f"{family}, " if kind == "bias" else ""
            ax.plot(x, mean, style, color=color, marker="o", markersize=4,
                    linewidth=2.0, zorder=3, label=f"{label} ({text}{seeds} "
                    f"seed{'s' if seeds != 1 else ''})")
            # the band: ± one std over seeds; each seed thin
            ax.fill_between(x, [m - s for m, s in zip(mean, std)],
                            [m + s for m, s in zip(mean, std)],
                            color=color, alpha=0.18, linewidth=0, zorder=1)
            if seeds > 1:
                for row in per_seed:
                    ax.plot(x, row, style, color=color, linewidth=0.7,
                            alpha=0.45, zorder=2)
            if kind == "bias":
                lo, _ = mean_std([series(r, "eval/bias_p10", last) for r in members])
                hi, _ = mean_std([series(r, "eval/bias_p90", last) for r in members])
                for edge in (lo, hi):
                    ax.plot(x, edge, ":", color=color, linewidth=1.0,
                            alpha=0.8, zorder=2)
        if kind == "bias":
            ax.axhline(0.0, color="black", linewidth=0.8, linestyle=":")
            ax.set_ylabel("bias  v̂(s₀) − return  (< 0: underestimates)")
        else:
            ax.set_ylabel("expected return  (mean wᵀG over test tasks)")
        ax.set_xlabel("iteration (policies trained)")
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{env} — {budget_text([m for _, _, m in entries])}")
        # what the band and the thin lines are, after the groups
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch
        handles, names = ax.get_legend_handles_labels()
        handles.append(Patch(color="0.5", alpha=0.3, linewidth=0))
        names.append("band: mean ± 1 std over seeds")
        if any(len(m) > 1 for _, _, m in entries):
            handles.append(Line2D([], [], color="0.5", linewidth=0.7))
            names.append("thin: one seed")
        if kind == "bias":
            handles.append(Line2D([], [], color="0.5", linestyle=":",
                                  linewidth=1.0))
            names.append("dotted: p10 / p90 over test tasks")
        ax.legend(handles, names, loc="best", frameon=True, framealpha=0.85,
                  edgecolor="none")
        summary.append(f"{env}: " + ", ".join(counts))
    for index in range(n, rows * columns):
        axes[index // columns][index % columns].set_visible(False)

    default_titles = {
        "return": "Expected return per iteration (mean ± std over seeds)",
        "risk": "Expected return per risk operator (mean ± std over seeds)",
        "fractions": "Expected return per fraction kind (mean ± std over seeds)",
        "bias": "Mean bias per iteration (mean ± std over seeds)",
    }
    fig.suptitle(textwrap.fill(title or default_titles[kind],
                               width=int(60 * columns)))
    parent = os.path.dirname(os.path.abspath(out))
    os.makedirs(parent, exist_ok=True)
    try:
        fig.savefig(out, dpi=DPI)
    except (ValueError, OSError) as e:
        raise UserError(f"cannot write '{out}': {e}")
    plt.close(fig)
    width, height = round(WIDTH * columns * DPI), round(HEIGHT * rows * DPI)
    print(f"dsf plot: wrote {out} ({width}x{height} px, kind {kind}, "
          f"{len(plotted)} runs)")
    for line in summary:
        print("  " + line)


# ---------------------------------------------------------------- fronts


def read_json(path):
    import json
    try:
        with open(path, "rb") as f:
            return json.loads(f.read().decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as e:
        raise UserError(f"{path}: not JSON written by dsf ({e})") from None


def read_vectors(path, key="vectors"):
    """The list of equal-length number lists under `key` of a JSON file."""
    data = read_json(path)
    vectors = data.get(key) if isinstance(data, dict) else None
    if not isinstance(vectors, list) or not all(
            isinstance(v, list) and all(isinstance(x, (int, float)) for x in v)
            for v in vectors):
        raise UserError(f"{path}: no '{key}' list of value vectors")
    if len({len(v) for v in vectors}) > 1:
        raise UserError(f"{path}: '{key}' vectors of different lengths")
    return [[float(x) for x in v] for v in vectors], data


def load_front(run):
    """The run's CCS, the weight of each vector and its true front (or None),
    from ccs.json and true_front.json; None when the run has no ccs.json."""
    path = os.path.join(run["path"], "ccs.json")
    if not os.path.isfile(path):
        return None
    vectors, data = read_vectors(path)
    weights = data.get("weights") if isinstance(data.get("weights"), list) else []
    true_path = os.path.join(run["path"], "true_front.json")
    true, source = None, ""
    if os.path.isfile(true_path):
        true, true_data = read_vectors(true_path)
        source = str(true_data.get("source", ""))
        if vectors and true and len(true[0]) != len(vectors[0]):
            raise UserError(f"{true_path}: vectors of {len(true[0])} "
                            f"objectives, ccs.json's have {len(vectors[0])}")
    return {"ccs": vectors, "weights": weights, "true": true,
            "source": source}


FRONT_SOURCES = {"deep_sea_treasure_front": "Deep Sea Treasure's front",
                 "exact_ccs": "exact CCS (value iteration)"}


def front_metrics_text(run):
    """The run's last MORL metrics as text lines for the panel."""
    lines = []
    for key, name in (("morl/hypervolume", "hypervolume"),
                      ("morl/sparsity", "sparsity"), ("morl/igd", "IGD"),
                      ("morl/max_utility_loss", "max utility loss"),
                      ("eval/eum", "EUM")):
        values = run["metrics"].get(key)
        if values:
            lines.append(f"{name} {values[max(values)]:.4g}")
    return lines


def plot_front(runs, out, title):
    plt = import_pyplot()
    loaded = [(r, load_front(r)) for r in runs]
    fronts = [(r, f) for r, f in loaded if f is not None and f["ccs"]]
    if not fronts:
        raise UserError(f"none of the {len(runs)} run(s) has a CCS (ccs.json "
                        "with value vectors); plot outer-loop runs (sfols, "
                        "rdsfols, wcpi, dgpi_wcpi)")
    for r, f in loaded:
        if f is None or not f["ccs"]:
            print(f"dsf plot: skipping {r['path']}: no CCS in ccs.json (a "
                  "single-task run, or no iteration finished yet)",
                  file=sys.stderr)
    # one panel per run and pair of objectives
    panels = []
    for r, f in fronts:
        d = len(f["ccs"][0])
        pairs = [(0, 0)] if d == 1 else [
            (i, j) for i in range(d) for j in range(i + 1, d)]
        for pair in pairs:
            panels.append((r, f, pair, d))
    n = len(panels)
    columns = min(n, MAX_COLUMNS)
    rows = math.ceil(n / columns)
    set_style(plt)
    fig, axes = plt.subplots(rows, columns, squeeze=False,
                             figsize=(WIDTH * columns, HEIGHT * rows), dpi=DPI,
                             layout="constrained")
    ccs_color, true_color = "#1f77b4", "#7f7f7f"
    for index, (r, f, (i, j), d) in enumerate(panels):
        ax = axes[index // columns][index % columns]
        ccs, true = f["ccs"], f["true"]
        if d == 1:
            xs, ys = list(range(1, len(ccs) + 1)), [v[0] for v in ccs]
            ax.set_xlabel("CCS vector")
            ax.set_ylabel("value (feature 0)")
        else:
            xs, ys = [v[i] for v in ccs], [v[j] for v in ccs]
            ax.set_xlabel(f"value of feature {i}")
            ax.set_ylabel(f"value of feature {j}")
        if true and d > 1:
            ordered = sorted(true, key=lambda v: (v[i], v[j]))
            if d == 2:  # a curve only where the points are the whole front
                ax.plot([v[i] for v in ordered], [v[j] for v in ordered],
                        linestyle="--", linewidth=1, color=true_color,
                        zorder=1)
            ax.scatter([v[i] for v in ordered], [v[j] for v in ordered],
                       s=110, facecolors="none", edgecolors=true_color,
                       linewidths=1.5, zorder=2,
                       label=f"true front ({len(true)}: "
                       f"{FRONT_SOURCES.get(f['source'], f['source'])})")
        if d == 2:
            # the CCS's own trade-off curve, in order along feature 0
            ordered = sorted(zip(xs, ys))
            ax.plot([p[0] for p in ordered], [p[1] for p in ordered],
                    linewidth=1.2, color=ccs_color, alpha=0.5, zorder=3)
        ax.scatter(xs, ys, s=36, color=ccs_color, edgecolors="white",
                   linewidths=0.6, zorder=4,
                   label=f"CCS value vectors ({len(ccs)})")
        if d > 2 and len(ccs) <= 30:
            # the vector's index in ccs.json, to follow it across projections
            for k, (x, y) in enumerate(zip(xs, ys)):
                ax.annotate(str(k + 1), (x, y), textcoords="offset points",
                            xytext=(5, 4), fontsize=8, color=ccs_color)
        ax.grid(True, alpha=0.3)
        name = os.path.basename(os.path.normpath(r["path"]))
        pair_text = f"  [features {i}, {j}]" if d > 2 else ""
        ax.set_title(textwrap.fill(name, width=60) + pair_text, fontsize=10)
        # the legend and the last iteration's metrics in the run's first
        # panel, where matplotlib finds the fewest points
        if (i, j) in ((0, 1), (0, 0)):
            metrics = front_metrics_text(r)
            ax.legend(loc="best", frameon=True, framealpha=0.9,
                      title="\n".join(metrics) or None, title_fontsize=9)
    for index in range(n, rows * columns):
        axes[index // columns][index % columns].set_visible(False)
    fig.suptitle(textwrap.fill(
        title or "CCS value vectors (discounted vector return from the start)",
        width=int(60 * columns)))
    save(fig, plt, out)
    width, height = round(WIDTH * columns * DPI), round(HEIGHT * rows * DPI)
    print(f"dsf plot: wrote {out} ({width}x{height} px, kind front, "
          f"{len(fronts)} runs)")
    for r, f in fronts:
        known = f", true front {len(f['true'])} points" if f["true"] else ""
        print(f"  {os.path.basename(os.path.normpath(r['path']))}: "
              f"{len(f['ccs'])} CCS vectors{known}")


def main(argv):
    parser = argparse.ArgumentParser(
        prog="dsf plot", description=__doc__.split("\n\n")[0])
    parser.add_argument("dirs", nargs="+", metavar="RUN_OR_SWEEP_DIR")
    parser.add_argument("--out", required=True, metavar="FILE.png")
    parser.add_argument("--kind", default="return", choices=KINDS)
    parser.add_argument("--title", default="")
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:
        return 0 if e.code == 0 else 2
    try:
        runs = [load_run(p) for p in find_runs(args.dirs)]
        if args.kind == "front":
            plot_front(runs, args.out, args.title)
        else:
            plot(runs, args.kind, args.out, args.title)
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
