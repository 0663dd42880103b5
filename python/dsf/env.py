"""dsf's environments with the Gymnasium and MO-Gymnasium APIs.

An environment of dsf returns reward features φ(s, a, s′), never a reward
(docs/design.md §4). ``DsfEnv`` is a ``gymnasium.Env`` whose reward is the
scalar wᵀφ for a task w that can be set; ``DsfMOEnv`` is its
multi-objective form, whose reward is the vector φ and which has a
``reward_space``, as MO-Gymnasium's environments do. Both put φ in
``info["phi"]``.

Observations are what dsf's learners see: the vector x (a ``Box``) for the
MuJoCo environments, the state index (a ``Discrete``) for the tabular ones,
whose vector encoding ``observe(state)`` gives. Episodes end as in dsf:
``terminated`` at a terminal state, ``truncated`` at the environment's step
limit (``max_steps``), so no TimeLimit wrapper is needed.

Seeds: ``reset(seed=S)`` starts the same episodes as ``dsf rollout --seed
S``; so the same seed and actions give the same φ as the rollout's CSV.
"""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium
import numpy as np
from gymnasium import spaces

from dsf import _dsf
from dsf._errors import InvalidArgument


def environments() -> list[dict]:
    """The registry (``dsf envs``): name, help and parameters of each."""
    return _dsf.environments()


class DsfEnv(gymnasium.Env):
    """An environment of dsf's registry with the Gymnasium API.

    Args:
        spec: a registry string, e.g. ``"four_room"`` or
            ``"hopper(levels=5)"`` (``dsf.environments()`` lists them).
        w: the task whose scalar reward wᵀφ ``step`` returns; the uniform
            weights 1/d by default. ``env.w`` sets it later.
    """

    metadata = {"render_modes": []}

    def __init__(self, spec: str, w: Sequence[float] | None = None):
        super().__init__()
        self._env = _dsf.Environment(spec)
        info = self._env.spec
        self.env_spec: dict = info
        self.name: str = info["name"]
        self.feature_dim: int = info["feature_dim"]
        self.gamma: float = info["gamma"]
        self.max_steps: int = info["max_steps"]
        self.tabular: bool = info["num_states"] > 0
        if self.tabular:
            self.observation_space = spaces.Discrete(info["num_states"])
        else:
            self.observation_space = spaces.Box(
                -np.inf, np.inf, shape=(info["obs_dim"],), dtype=np.float32)
        self.action_space = spaces.Discrete(info["num_actions"])
        self.w = (np.full(self.feature_dim, 1.0 / self.feature_dim)
                  if w is None else w)

    @property
    def w(self) -> np.ndarray:
        """The task [d] of the scalar reward wᵀφ."""
        return self._w

    @w.setter
    def w(self, value: Sequence[float]) -> None:
        w = np.asarray(value, dtype=np.float64)
        if w.shape != (self.feature_dim,) or not np.all(np.isfinite(w)):
            raise InvalidArgument(
                f"w must be {self.feature_dim} finite numbers (one per "
                f"feature of {self.name}), got {np.asarray(value).tolist()}")
        self._w = w

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None):
        if seed is not None and (not isinstance(seed, int) or seed < 0
                                 or seed >= 2**63):
            raise InvalidArgument(
                f"seed {seed!r}: must be an integer in [0, 2^63)")
        super().reset(seed=seed)
        x, state = self._env.reset(seed)
        return self._observation(x, state), {"phi": np.zeros(self.feature_dim)}

    def step(self, action):
        if not self.action_space.contains(action):
            raise InvalidArgument(
                f"action {action!r} is not one of the {self.action_space.n} "
                f"actions 0..{self.action_space.n - 1}")
        x, phi, terminated, truncated, state = self._env.step(int(action))
        return (self._observation(x, state), self._reward(phi), terminated,
                truncated, {"phi": phi})

    def observe(self, state: int) -> np.ndarray:
        """The observation vector x that a tabular state is encoded as."""
        return self._env.observe(int(state))

    def control_of(self, action: int) -> np.ndarray:
        """The control vector an action applies (empty for tabular envs)."""
        return self._env.control_of(int(action))

    def _observation(self, x: np.ndarray, state: int):
        return state if self.tabular else x

    def _reward(self, phi: np.ndarray):
        return float(self._w @ phi)


class DsfMOEnv(DsfEnv):
    """The multi-objective form: the reward is the vector φ [d] (float32,
    as MO-Gymnasium's), with ``reward_space`` its Box."""

    def __init__(self, spec: str):
        super().__init__(spec)
        self.reward_space = spaces.Box(
            -np.inf, np.inf, shape=(self.feature_dim,), dtype=np.float32)
        self.reward_dim = self.feature_dim

    def _reward(self, phi: np.ndarray):
        return phi.astype(np.float32)


def make_env(spec: str, w: Sequence[float] | None = None,
             multi_objective: bool = False) -> DsfEnv:
    """An environment of dsf's registry (``dsf envs``) with the Gymnasium
    API: scalar reward wᵀφ, or with ``multi_objective=True`` the vector φ."""
    if multi_objective:
        if w is not None:
            raise InvalidArgument(
                "w is the task of the scalar reward; a multi-objective "
                "environment returns φ itself (drop w, or multi_objective)")
        return DsfMOEnv(spec)
    return DsfEnv(spec, w)
