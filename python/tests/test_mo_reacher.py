"""dsf's `reacher` against MO-Gymnasium's mo-reacher-v5 (issue 16, item 4).

Runs tools/compare_mo_reacher.py's comparison: dsf's random-policy rollout
(`$DSF_BINARY rollout reacher`) replayed in MO-Gymnasium from dsf's reset
state. Skipped unless DSF_BINARY names the dsf binary:

    DSF_BINARY=build/dsf build/venv/bin/python -m pytest python/tests

The tolerances are the script's (its docstring says where each comes from).
Measured over seeds 0..39 × 3 episodes × 50 steps (6000 steps), dsf at
MuJoCo 2.2.2 against MO-Gymnasium 1.3.3 at MuJoCo 4.2.0:

  φ of the same state, MO's solver converged   ≤ 2.2e-10  (tolerance 1e-9)
  observations beyond float32 rounding, conv.  ≤ 2.5e-10  (tolerance 1e-9)
  φ of the same state, MO as shipped           ≤ 5.1e-8   (tolerance 1e-6)
  observations beyond float32 rounding, ship.  ≤ 1.04e-7  (tolerance 1e-6)
  MO's reward vs float32 φ(state before step,
      stale RK4-stage kinematics)              0 exactly  (tolerance 6e-8)
  |r_t − φ_t|, MO's reward of the same step    0.17 .. 0.46 per run
  |r_(t+1) − φ_t| without / with joint limit   ≤ 1.8e-5 / ≤ 3.8e-2

Seed 0 (the script's default) and seed 34
(the largest as-shipped Δφ of the 40 seeds, 3.9e-8) are run here; the whole
file takes ~10 s.
"""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "tools" / "compare_mo_reacher.py"
DSF = os.environ.get("DSF_BINARY")

pytestmark = pytest.mark.skipif(
    not DSF, reason="DSF_BINARY is not set (the path of the dsf binary, "
    "e.g. DSF_BINARY=build/dsf); the comparison runs `dsf rollout reacher`")

pytest.importorskip("mo_gymnasium")


def _load_script():
    spec = importlib.util.spec_from_file_location("compare_mo_reacher",
                                                  SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


cmp = _load_script()
SEEDS = (0, 34)
CHECKS = (
    "frame skip × timestep",
    "time limit",
    "action map",
    "reset state",
    "targets",
    "truncation",
    "φ of the same state, MO's solver converged",
    "observations, MO's solver converged",
    "φ of the same state, MO as shipped",
    "observations, MO as shipped",
    "MO reward = φ of the state before the step",
)


@pytest.fixture(scope="module")
def results():
    dsf = str(Path(DSF).resolve())
    assert os.path.exists(dsf), f"DSF_BINARY={DSF} does not exist"
    return {seed: cmp.compare(dsf, steps=150, seed=seed) for seed in SEEDS}


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", CHECKS)
def test_check(results, seed, name):
    got = {n: (ok, detail) for n, ok, detail in results[seed].checks}
    assert name in got, f"the script no longer runs the check {name!r}"
    ok, detail = got[name]
    assert ok, f"seed {seed}: {name}: {detail}"


@pytest.mark.parametrize("seed", SEEDS)
def test_all_checks_known(results, seed):
    # a check added to the script without a name here would go untested
    assert {n for n, _, _ in results[seed].checks} == set(CHECKS)


@pytest.mark.parametrize("seed", SEEDS)
def test_tolerances_hold_per_step(results, seed):
    res = results[seed]
    steps = [r for r in res.rows if r.t > 0]
    assert len(steps) == 150
    assert max(r.d_phi_conv for r in steps) <= cmp.TOL_PHI_CONVERGED
    assert max(r.d_phi for r in steps) <= cmp.TOL_PHI
    assert max(r.d_obs_excess for r in res.rows) <= cmp.TOL_OBS


@pytest.mark.parametrize("seed", SEEDS)
def test_mo_reward_is_one_step_behind(results, seed):
    # difference 1 of the script: MO's reward of step t is φ of the state
    # before the step, so the same-step comparison is off by a step's motion
    # while the next step's reward is within the stale-kinematics residual
    res = results[seed]
    assert res.max("d_rew_same") > 0.1
    assert res.max("d_rew_next", lambda r: not r.limit) < 1e-4


def test_tolerances_are_the_documented_ones():
    # the numbers this file's docstring and the script's docstring state
    assert (cmp.TOL_PHI_CONVERGED, cmp.TOL_OBS_CONVERGED) == (1e-9, 1e-9)
    assert (cmp.TOL_PHI, cmp.TOL_OBS) == (1e-6, 1e-6)
    assert cmp.TOL_REWARD_F32 == 6e-8


def test_script_exit_status():
    p = subprocess.run(
        [sys.executable, str(SCRIPT), "--dsf", str(Path(DSF).resolve()),
         "--steps", "50", "--seed", "1", "--quiet"],
        capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "agreement within the tolerances" in p.stdout
