#!/usr/bin/env python3
"""Learning quality on FourRoom against the exact optimum (issue 15).

Trains the exact learner's SFOLS once (its GPI over the complete CCS is the
optimal policy of every test task, so its final expected return over the
test tasks is the exact optimum), then each learned config for every seed,
and prints per OLS iteration the expected return over the same test tasks
as a percentage of the exact optimum: mean over seeds with a 95% t interval.
Writes every row to OUT/quality.csv.

    build/venv/bin/python tools/four_room_quality.py [--steps 100000]
        [--iterations 30] [--seeds 0,1,2] [--out runs/four_room_quality]
        [CONFIG ...]      # default configs/four_room_sfols.toml, _rdsfols.toml

Runs already finished in OUT are not trained again (dsf's own resume).
"""

import argparse
import csv
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
try:
    import dsf
except ImportError:  # the package built by tools/setup.sh, not installed
    sys.path.insert(0, os.path.join(ROOT, "build", "python"))
    import dsf

# two-sided 95% Student t quantiles by degrees of freedom
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447,
       7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228}


def mean_ci(values):
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, float("nan")
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    return mean, T95.get(n - 1, 1.96) * sd / math.sqrt(n)


def train(config, out, overrides):
    """The run of config with overrides in out: trained, or resumed, or
    read back when it finished before."""
    checked = dsf._dsf.check_config(config, [f"{k}={v}" for k, v in
                                             overrides.items()], out)
    run_dir = checked["run_dir"]
    if os.path.isfile(os.path.join(run_dir, "summary.json")):
        return dsf.load_run(run_dir)
    if os.path.isdir(os.path.join(run_dir, "checkpoint")):
        return dsf.train(resume=run_dir)
    return dsf.train(config, overrides=overrides, out=out, overwrite=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("configs", nargs="*", default=[
        os.path.join(ROOT, "configs", "four_room_sfols.toml"),
        os.path.join(ROOT, "configs", "four_room_rdsfols.toml")])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--out", default="runs/four_room_quality")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]

    print("exact optimum: SFOLS with the exact learner (complete CCS)")
    exact = train(os.path.join(ROOT, "configs", "four_room_sfols_exact.toml"),
                  os.path.join(args.out, "exact"), {})
    optimum = exact.summary["expected_return"]
    print(f"exact optimal expected return over the test tasks: {optimum:.6f} "
          f"({exact.summary['ccs_size']} CCS vectors)\n")

    rows = []
    for config in args.configs:
        name = os.path.splitext(os.path.basename(config))[0]
        per_seed = {}
        rates = []
        for seed in seeds:
            run = train(config, os.path.join(args.out,
                                             f"{name}_{args.steps}"),
                        {"seed": seed, "train.steps": args.steps,
                         "ols.max_iterations": args.iterations})
            m = run.metrics["eval/expected_return"]
            per_seed[seed] = {int(i): v for i, v in zip(m["iteration"],
                                                         m["value"])}
            # environment steps over training seconds, every iteration
            steps = run.metrics["train/steps"]["value"].sum()
            seconds = run.metrics["train/seconds"]["value"].sum()
            rates.append(steps / seconds if seconds > 0 else float("nan"))
        iterations = sorted(set().union(*per_seed.values()))
        print(f"{name}: {args.steps} steps per task, seeds {args.seeds}")
        print("  iteration  expected return (mean ± 95% CI)  % of optimum")
        for it in iterations:
            # a run that stopped early keeps its last library
            values = [per_seed[s].get(it, per_seed[s][max(per_seed[s])])
                      for s in seeds]
            mean, ci = mean_ci(values)
            pct = [100 * v / optimum for v in values]
            pmean, pci = mean_ci(pct)
            print(f"  {it:9d}  {mean:.4f} ± {ci:.4f}"
                  f"{'':14s}{pmean:6.2f} ± {pci:.2f}")
            for s, v in zip(seeds, values):
                rows.append({"config": name, "seed": s, "iteration": it,
                             "expected_return": v, "optimum": optimum,
                             "percent": 100 * v / optimum})
        rate, rate_ci = mean_ci(rates)
        print(f"  training speed: {rate:,.0f} ± {rate_ci:,.0f} env steps/s\n")

    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "quality.csv")
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"rows: {path}")


if __name__ == "__main__":
    main()
