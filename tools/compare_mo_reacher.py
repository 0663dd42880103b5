#!/usr/bin/env python3
"""dsf's `reacher` against MO-Gymnasium's mo-reacher, step by step.

    build/venv/bin/python tools/compare_mo_reacher.py [--dsf build/dsf]
        [--steps 150] [--seed 0] [--env-id mo-reacher-v5] [--quiet]

Runs `dsf rollout reacher --policy random` for --steps steps (episodes of 50),
then replays every episode in MO-Gymnasium: MO's own reset, then
env.unwrapped.set_state(qpos, qvel) with the state read back from dsf's reset
observation (θ = atan2(sin, cos), θ̇ = 10·obs; the targets are not in the
observation: both have them fixed, checked), then dsf's recorded actions one
by one, three times: MO as shipped; MO with its constraint solver run to
convergence (model.opt.tolerance = 0); MO from its own reset positions.
Per step (the table):

  |Δobs|      dsf's observation vs MO's (cos θ0, cos θ1, sin θ0, sin θ1,
              0.1 θ̇0, 0.1 θ̇1 in both; dsf's float32, MO's float64)
  |Δφ|        dsf's φ_t = φ(s_{t-1}, a, s_t) vs MO's formula
              1 − 4‖tip_xy − target_i‖ on MO's state s_t after the step
              (fresh kinematics): the same function of the same state, i.e.
              the physics check (MuJoCo 2.2.2 + models/reacher.xml against
              MuJoCo 4.x + mo_reacher.xml)
  |Δφ|conv    the same with MO's solver run to convergence
  |r_t-φ_t|   MO's vector reward of the same step (what a learner gets)
  |r_t+1-φ_t| MO's reward of the NEXT step against dsf's φ_t
  lim         1 where joint1's limit (±3 rad) acts in the step

and once: the action → control map (dsf's ctrl_* columns, plus `--policy k`
for actions the random rollout did not take, against MO's action_dict),
frame skip and timestep, the time limit, the targets, truncation and
termination, the reset state.

What differs:

 1. MO's reward is computed BEFORE the step, from the state the action is
    taken in: step t returns φ(s_{t-1}), dsf's step t φ(s_t). MO's rewards
    of an episode are φ(s_0..s_49), dsf's φ(s_1..s_50); |r_t − φ_t| is one
    step's change of φ (0.17..0.46 at most per run). Reported, not a
    failure.
 2. MO's reward reads data.xpos, which mj_step leaves at the kinematics of
    the last RK4 stage of the previous step's last substep (positions
    q + h·(v + h/2·a₁), not the step's result); only the first step, after
    set_state's mj_forward, sees exact kinematics. Checked: r_1 =
    float32(φ(s_0)) and r_{t+1} = float32(φ(stage-4 positions of step t,
    recomputed here)) to float32 rounding. So |r_{t+1} − φ_t| ≤ 1.8e-5 on
    steps where the joint limit does not act, up to 3.8e-2 where it does.
 3. MO's reward is float32 (rounding ≤ 6e-8 in [−1, 1]); dsf's φ double.
 4. MO resets θ to (0, 3.1415/2), dsf to (0, π/2) exactly: 4.6e-5 rad apart
    (overridden by the replay; its effect on φ, from the third replay, is
    reported: 2e-5 .. 1.1e-2 over seeds 0..39, the large values where the
    offset changes a joint-limit contact).
 5. The constraint solver: MuJoCo 4.x (MO) stops at opt.tolerance = 1e-8
    short of the solution that dsf's MuJoCo 2.2.2 reaches, which moves φ
    by up to ~5e-8 once the joint limit has acted (the difference then
    persists: nothing restores the angles). With MO's solver run to
    convergence dsf and MO agree to ~1e-10 (the float32 start state).
 6. Models: MO's has four target bodies with two slide joints each
    (nq = nv = 10; qpos[2:10] = the goals), dsf's has the targets as sites
    (nq = nv = 2); the targets do not move (zero velocity, nothing collides)
    and are not coupled to the arm. In mo-reacher-v4, reset_model zeroes
    only qvel[-2:], so targets 1..3 keep the U(±0.005) velocity noise and
    drift (up to 5e-3 per 1 s episode); v5, the default here, zeroes
    qvel[2:]. The replay sets the target velocities to zero.
 7. The same in both (checked): frame skip 2 × timestep 0.01 RK4, gear 200,
    the 9 actions {−1,0,1}² with the last actuator fastest, the targets
    (0.14, 0), (−0.14, 0), (0, 0.14), (0, −0.14) in that order, never
    terminated, truncated at step 50; the reset velocity noise is U(±0.005)
    in both (different generators, hence set_state).

Tolerances, per entry and step, from seeds 0..39 × 3 episodes × 50 steps
(6000 steps; 1..3 episodes of each seed reach the joint limit):
  MO converged:  |Δφ| ≤ TOL_PHI_CONVERGED = 1e-9 (measured ≤ 2.2e-10);
                 |Δobs| ≤ ½ ulp_float32 + TOL_OBS_CONVERGED = 1e-9 (excess
                 over float32 rounding measured ≤ 2.5e-10). What remains is
                 the start velocity, known to float32 only.
  MO as shipped: |Δφ| ≤ TOL_PHI = 1e-6 (measured ≤ 5.1e-8; ≤ 2.2e-10 on
                 episodes that never reach the limit); |Δobs| ≤ ½ ulp +
                 TOL_OBS = 1e-6 (excess measured ≤ 1.04e-7): difference 5.
  Rewards:       explanation 2 to TOL_REWARD_F32 = 6e-8 (one float32 ulp at
                 0.5..1), stage-4 positions recomputed to TOL_STAGE4_XPOS.
  Anything that differs for real is far outside: MO's own reset θ1 alone
  gives ≥ 2e-5, a step's lag 0.17.

Exit status: 0 every check passed; 1 a check failed (the summary says which
and by how much); 2 a usage or setup error (dsf binary missing, no
mo_gymnasium).
"""

import argparse
import csv
import errno
import io
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

TOL_PHI_CONVERGED = 1e-9
TOL_OBS_CONVERGED = 1e-9
TOL_PHI = 1e-6
TOL_OBS = 1e-6
TOL_REWARD_F32 = 6e-8
TOL_STAGE4_XPOS = 1e-9
# kReacherTargets (src/dsf/envs/mujoco/reacher.h), φ_0..φ_3
DSF_TARGETS = [(0.14, 0.0), (-0.14, 0.0), (0.0, 0.14), (0.0, -0.14)]
DSF_MAX_STEPS = 50  # kReacherMaxSteps
MO_RESET_THETA1 = 3.1415 / 2  # mo_gymnasium/envs/mujoco/reacher_v5.py


def run_dsf(dsf, args, tries=15):
    """Runs dsf with args; retries while the binary is missing or busy (it
    may be relinked by a build running beside this)."""
    last = None
    for _ in range(tries):
        if not os.path.exists(dsf):
            last = f"{dsf} does not exist"
        else:
            try:
                p = subprocess.run([dsf, *args], capture_output=True,
                                   text=True, timeout=120)
            except OSError as e:
                if e.errno not in (errno.ETXTBSY, errno.ENOENT, errno.EACCES):
                    raise
                last = f"{dsf}: {e}"
            else:
                if p.returncode == 0:
                    return p.stdout
                raise RuntimeError(
                    f"{dsf} {' '.join(args)} exited {p.returncode}: "
                    f"{p.stderr.strip()}")
        time.sleep(2)
    raise FileNotFoundError(last)


def parse_rollout(text):
    """CSV of `dsf rollout` → {episode: [rows]}, row 0 the reset row."""
    eps = {}
    for r in csv.DictReader(io.StringIO(text)):
        eps.setdefault(int(r["episode"]), []).append(r)
    return eps


def vec(row, prefix, n):
    return [float(row[f"{prefix}_{i}"]) for i in range(n)]


def obs_vec(row):
    """dsf's observation: float32 written as the shortest text that reads
    back to the same float32, so it must be read back as a float32 (read as
    a double it is off by up to ~1 float32 ulp)."""
    import numpy as np
    return np.array([np.float32(row[f"obs_{i}"]) for i in range(6)],
                    dtype=np.float64)


@dataclass
class StepRow:
    episode: int
    t: int
    action: int
    d_obs: float           # max |Δobs|
    d_obs_excess: float    # max(|Δobs| − ½ ulp_f32) over the entries
    d_phi: float           # dsf φ_t vs φ(MO's s_t), MO as shipped
    d_phi_conv: float      # the same, MO's solver run to convergence
    d_rew_same: float      # |r_t − φ_t|
    d_rew_next: float      # |r_{t+1} − φ_t|, nan on the last step
    limit: bool            # joint1's limit acts in the step (any RK4 stage)


@dataclass
class Result:
    rows: list = field(default_factory=list)
    checks: list = field(default_factory=list)   # (name, ok, detail)
    notes: list = field(default_factory=list)    # informational lines

    @property
    def ok(self):
        return all(ok for _, ok, _ in self.checks)

    def check(self, name, ok, detail):
        self.checks.append((name, bool(ok), detail))

    def max(self, attr, where=None):
        vals = [getattr(r, attr) for r in self.rows
                if (where is None or where(r))
                and not math.isnan(getattr(r, attr))]
        return max(vals) if vals else float("nan")


def compare(dsf, steps=150, seed=0, env_id="mo-reacher-v5"):
    import numpy as np
    import mujoco
    import mo_gymnasium

    res = Result()
    eps = parse_rollout(run_dsf(dsf, ["rollout", "reacher", "--steps",
                                      str(steps), "--seed", str(seed),
                                      "--policy", "random"]))
    env = mo_gymnasium.make(env_id)
    u = env.unwrapped
    m = u.model
    h = m.opt.timestep
    scratch = mujoco.MjData(m)
    tip = m.body("fingertip").id
    targets = [m.body(f"target{i}").id for i in range(1, 5)]
    j1 = m.joint("joint1").id

    def phi_of(xpos):
        return np.array([
            1.0 - 4.0 * np.linalg.norm(xpos[tip, :2] - xpos[t, :2])
            for t in targets])

    def kin(qpos):
        scratch.qpos[:] = qpos
        mujoco.mj_kinematics(m, scratch)
        return scratch.xpos.copy()

    def joint1_limited(d):
        return any(d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT
                   and d.efc_id[i] == j1 for i in range(d.nefc))

    def qacc(q, v, ctrl, flags):
        scratch.qpos[:] = q
        scratch.qvel[:] = v
        scratch.ctrl[:] = ctrl
        mujoco.mj_forward(m, scratch)
        flags.append(joint1_limited(scratch))
        return scratch.qacc.copy()

    def rk4_stages(q, v, ctrl):
        """The positions of mj_RungeKutta's last stage for one substep from
        (q, v) (X3 = X0 + h·F(X2); hinge/slide joints: positions add), and
        whether joint1's limit acts at any of the four stages."""
        flags = []
        a0 = qacc(q, v, ctrl, flags)
        v1 = v + h / 2 * a0
        a1 = qacc(q + h / 2 * v, v1, ctrl, flags)
        v2 = v + h / 2 * a1
        qacc(q + h / 2 * v1, v + h / 2 * a1, ctrl, flags)
        q3 = q + h * v2
        qacc(q3, v2, ctrl, flags)  # only the flag (velocity irrelevant: no
        # velocity-dependent constraint rows here)
        return kin(q3), any(flags)

    def half_ulp32(x):
        x = np.abs(np.asarray(x, dtype=np.float32))
        return (np.spacing(x).astype(np.float64)) / 2

    # -- the model and task constants --------------------------------------
    res.check("frame skip × timestep", u.frame_skip == 2 and h == 0.01,
              f"MO frame_skip {u.frame_skip}, timestep {h}, integrator "
              f"{mujoco.mjtIntegrator(m.opt.integrator).name}; "
              f"dsf 2 × 0.01 RK4")
    mo_max_steps = env.spec.max_episode_steps
    res.check("time limit", mo_max_steps == DSF_MAX_STEPS,
              f"MO max_episode_steps {mo_max_steps}, dsf {DSF_MAX_STEPS}")

    # -- the action → control map -------------------------------------------
    dsf_ctrl = {}
    for rs in eps.values():
        for r in rs[1:]:
            a = int(r["action"])
            c = tuple(vec(r, "ctrl", 2))
            if dsf_ctrl.setdefault(a, c) != c:
                res.check("action map", False,
                          f"dsf action {a} has two control vectors")
    for a in range(u.action_space.n):
        if a not in dsf_ctrl:
            one = parse_rollout(run_dsf(dsf, ["rollout", "reacher", "--steps",
                                              "1", "--policy", str(a)]))
            dsf_ctrl[a] = tuple(vec(one[0][1], "ctrl", 2))
    bad = [a for a in range(u.action_space.n)
           if tuple(map(float, u.action_dict[a])) != dsf_ctrl.get(a)]
    res.check("action map", not bad and len(dsf_ctrl) == u.action_space.n,
              "all 9 identical: " + " ".join(
                  f"{a}=({c[0]:+g},{c[1]:+g})"
                  for a, c in sorted(dsf_ctrl.items())) if not bad else
              "differ at " + ", ".join(
                  f"{a}: dsf {dsf_ctrl.get(a)} MO {u.action_dict[a]}"
                  for a in bad))

    # -- the episodes -------------------------------------------------------
    def replay(rs, q0, v0, tolerance, on_step):
        """Sets MO's state to (q0, v0), then takes dsf's actions with the
        solver tolerance given; on_step(r, ob, rew, term, trunc, limit,
        stage4_xpos) after each step."""
        default_tolerance = m.opt.tolerance
        m.opt.tolerance = tolerance
        try:
            u.set_state(q0, v0)
            for r in rs[1:]:
                a = int(r["action"])
                ctrl = np.array(u.action_dict[a])
                # the step's substeps again on scratch: whether the joint
                # limit acts, and the last substep's RK4 stage-4 positions
                q_sub, v_sub = u.data.qpos.copy(), u.data.qvel.copy()
                limit = False
                for _ in range(u.frame_skip):
                    x4, lim = rk4_stages(q_sub, v_sub, ctrl)
                    limit = limit or lim
                    scratch.qpos[:] = q_sub
                    scratch.qvel[:] = v_sub
                    scratch.ctrl[:] = ctrl
                    mujoco.mj_step(m, scratch)
                    q_sub, v_sub = scratch.qpos.copy(), scratch.qvel.copy()
                ob, rew, term, trunc, _ = env.step(a)
                on_step(r, ob, rew, term, trunc, limit, x4)
        finally:
            m.opt.tolerance = default_tolerance

    w = dict(reset_theta=0.0, target=0.0, target_vel=0.0, r1=0.0, stale=0.0,
             stage4=0.0, mo_theta=0.0, conv_phi=0.0, conv_obs=0.0)
    trunc_bad = []
    solver_tolerance = m.opt.tolerance
    for ep, rs in sorted(eps.items()):
        o0 = obs_vec(rs[0])
        env.reset(seed=seed * 1000 + ep)
        w["target_vel"] = max(w["target_vel"],
                              float(np.abs(u.data.qvel[2:]).max()))
        mo_q0 = u.data.qpos.copy()
        # dsf's reset state from its observation: θ = atan2(sin, cos) (exact
        # at the reset θ = (0, π/2); float32-accurate in general), θ̇ = 10·obs
        # (float32: ~6e-8 relative). The targets are not in dsf's
        # observation: MO's reset put them at its goals (checked below).
        qpos = mo_q0.copy()
        qpos[0] = math.atan2(o0[2], o0[0])
        qpos[1] = math.atan2(o0[3], o0[1])
        qvel = np.zeros(m.nv)
        qvel[:2] = 10.0 * o0[4:6]
        w["reset_theta"] = max(w["reset_theta"], abs(qpos[0]),
                               abs(qpos[1] - math.pi / 2))

        # 1. MO as shipped, from dsf's state: the table's rows
        u.set_state(qpos, qvel)
        w["target"] = max(w["target"], max(
            float(np.abs(u.data.xpos[t, :2] - DSF_TARGETS[i]).max())
            for i, t in enumerate(targets)))
        ob0 = u._get_obs()
        res.rows.append(StepRow(
            ep, 0, -1, float(np.abs(ob0 - o0).max()),
            float((np.abs(ob0 - o0) - half_ulp32(ob0)).max()),
            float("nan"), float("nan"), float("nan"), float("nan"), False))
        phi_s0 = phi_of(kin(qpos))
        ep_rows = []
        prev = {}

        def shipped(r, ob, rew, term, trunc, limit, x4):
            t = int(r["t"])
            o = obs_vec(r)
            phi_d = np.array(vec(r, "phi", 4))
            # MO's reward: φ of the state before the step, from the xpos
            # the previous mj_step left (exact only after set_state)
            if t == 1:
                w["r1"] = max(w["r1"], float(np.abs(
                    rew - phi_s0.astype(np.float32)).max()))
            else:
                w["stale"] = max(w["stale"], float(np.abs(
                    rew - prev["stale"].astype(np.float32)).max()))
                ep_rows[-1].d_rew_next = float(np.abs(rew - prev["phi"]).max())
            w["stage4"] = max(w["stage4"],
                              float(np.abs(x4 - u.data.xpos).max()))
            prev["stale"] = phi_of(x4)
            prev["phi"] = phi_d
            dsf_trunc = r["truncated"] == "1"
            if (dsf_trunc != trunc or term or r["terminated"] == "1"
                    or dsf_trunc != (t == DSF_MAX_STEPS)):
                trunc_bad.append((ep, t, dsf_trunc, trunc, term))
            ep_rows.append(StepRow(
                ep, t, int(r["action"]), float(np.abs(ob - o).max()),
                float((np.abs(ob - o) - half_ulp32(ob)).max()),
                float(np.abs(phi_of(kin(u.data.qpos)) - phi_d).max()),
                float("nan"), float(np.abs(rew - phi_d).max()), float("nan"),
                limit))

        replay(rs, qpos, qvel, solver_tolerance, shipped)

        # 2. the same with MO's constraint solver run to convergence
        conv = iter(ep_rows)

        def converged(r, ob, rew, term, trunc, limit, x4):
            row = next(conv)
            o = obs_vec(r)
            row.d_phi_conv = float(np.abs(
                phi_of(kin(u.data.qpos)) - np.array(vec(r, "phi", 4))).max())
            w["conv_phi"] = max(w["conv_phi"], row.d_phi_conv)
            w["conv_obs"] = max(w["conv_obs"], float(
                (np.abs(ob - o) - half_ulp32(ob)).max()))

        replay(rs, qpos, qvel, 0.0, converged)

        # 3. MO's own reset positions θ = (0, 3.1415/2), dsf's velocities
        def own_theta(r, ob, rew, term, trunc, limit, x4):
            w["mo_theta"] = max(w["mo_theta"], float(np.abs(
                phi_of(kin(u.data.qpos)) - np.array(vec(r, "phi", 4))).max()))

        q_mo = qpos.copy()
        q_mo[:2] = mo_q0[:2]
        replay(rs, q_mo, qvel, solver_tolerance, own_theta)
        res.rows.extend(ep_rows)

    steps_rows = [r for r in res.rows if r.t > 0]
    limited = {r.episode for r in res.rows if r.limit}
    res.check("reset state", w["reset_theta"] == 0.0,
              f"dsf's reset θ = (0, π/2) exactly (max offset "
              f"{w['reset_theta']:.2g}); MO's own reset θ1 = 3.1415/2 = "
              f"{MO_RESET_THETA1!r}, {math.pi / 2 - MO_RESET_THETA1:.3g} rad "
              f"less (overridden by set_state)")
    res.check("targets", w["target"] < 1e-12,
              f"MO's target bodies at dsf's kReacherTargets, max offset "
              f"{w['target']:.2g}")
    res.check("truncation", not trunc_bad and steps_rows,
              "never terminated, truncated exactly at t = 50 in both" if
              not trunc_bad else f"differ at (ep, t, dsf, MO trunc, MO term) "
              f"{trunc_bad[:5]}")
    d_phi = res.max("d_phi")
    res.check("φ of the same state, MO's solver converged",
              w["conv_phi"] <= TOL_PHI_CONVERGED,
              f"max |Δφ| {w['conv_phi']:.3g} (tolerance "
              f"{TOL_PHI_CONVERGED:g}) with MO's opt.tolerance = 0")
    res.check("observations, MO's solver converged",
              w["conv_obs"] <= TOL_OBS_CONVERGED,
              f"beyond float32 rounding {max(w['conv_obs'], 0.0):.3g} "
              f"(tolerance ½ ulp + {TOL_OBS_CONVERGED:g})")
    res.check("φ of the same state, MO as shipped", d_phi <= TOL_PHI,
              f"max |Δφ| {d_phi:.3g} (tolerance {TOL_PHI:g}; opt.tolerance "
              f"{solver_tolerance:g}); on episodes where the joint limit "
              f"never acted "
              f"{res.max('d_phi', lambda r: r.episode not in limited):.3g}")
    ob_x = max(r.d_obs_excess for r in res.rows)
    res.check("observations, MO as shipped", ob_x <= TOL_OBS,
              f"max |Δobs| {res.max('d_obs'):.3g}; beyond float32 rounding "
              f"{max(ob_x, 0.0):.3g} (tolerance ½ ulp + {TOL_OBS:g})")
    res.check("MO reward = φ of the state before the step",
              w["r1"] <= TOL_REWARD_F32 and w["stale"] <= TOL_REWARD_F32
              and w["stage4"] <= TOL_STAGE4_XPOS,
              f"r_1 = float32 φ(s_0) to {w['r1']:.2g}; r_(t+1) = float32 φ "
              f"of step t's RK4-stage-4 positions to {w['stale']:.2g} "
              f"(stage-4 xpos recomputed to {w['stage4']:.2g})")
    res.notes += [
        f"MO reward of the same step vs dsf φ: max |r_t − φ_t| "
        f"{res.max('d_rew_same'):.3g} (MO's is φ of the state the action is "
        f"taken in, dsf's of the state it leads to)",
        f"MO reward of the next step vs dsf φ: max |r_(t+1) − φ_t| "
        f"{res.max('d_rew_next'):.3g}; on steps without the joint limit "
        f"{res.max('d_rew_next', lambda r: not r.limit):.3g} (stale "
        f"RK4-stage kinematics + float32); MO never reports φ(s_50)",
        f"MO's own reset θ = (0, 3.1415/2) instead of (0, π/2): max |Δφ| "
        f"{w['mo_theta']:.3g}",
        f"{env_id} reset: target velocities up to {w['target_vel']:.3g} "
        f"(v4 leaves the noise on targets 1..3; the replay sets them to 0)",
        f"{len(eps)} episodes, {len(steps_rows)} steps, seed {seed}, "
        f"{len(limited)} episodes reach joint1's limit; MuJoCo "
        f"{mujoco.__version__} (MO) vs dsf's build",
    ]
    env.close()
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dsf", default=str(REPO / "build" / "dsf"),
                    help="the dsf binary (default: build/dsf of this repo)")
    ap.add_argument("--steps", type=int, default=150,
                    help="dsf rollout steps in all (episodes of 50)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--env-id", default="mo-reacher-v5")
    ap.add_argument("--quiet", action="store_true",
                    help="the summary only, no per-step table")
    a = ap.parse_args(argv)
    if a.steps < 1:
        ap.error("--steps must be at least 1")
    try:
        import mo_gymnasium  # noqa: F401
    except ImportError as e:
        print(f"error: {e}; run with build/venv/bin/python", file=sys.stderr)
        return 2
    try:
        res = compare(a.dsf, a.steps, a.seed, a.env_id)
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    if not a.quiet:
        print(f"{'ep':>3} {'t':>3} {'a':>2} {'|Δobs|':>9} {'|Δφ|':>9} "
              f"{'|Δφ|conv':>9} {'|r_t-φ_t|':>10} {'|r_t+1-φ_t|':>11} lim")
        for r in res.rows:
            print(f"{r.episode:>3} {r.t:>3} {r.action if r.t else '':>2} "
                  f"{r.d_obs:9.2e} {r.d_phi:9.2e} {r.d_phi_conv:9.2e} "
                  f"{r.d_rew_same:10.2e} {r.d_rew_next:11.2e} "
                  f"{int(r.limit):>3}")
        print()
    for name, ok, detail in res.checks:
        print(f"{'ok  ' if ok else 'FAIL'} {name}: {detail}")
    for n in res.notes:
        print(f"note {n}")
    print("agreement within the tolerances" if res.ok else
          "DISAGREEMENT (see FAIL lines)")
    return 0 if res.ok else 1


if __name__ == "__main__":
    sys.exit(main())
