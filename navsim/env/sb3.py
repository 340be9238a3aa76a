"""Stable-Baselines3 adapter: :class:`NavsimVecEnv`, an SB3 ``VecEnv`` over one Taichi batch.

SB3 does not accept a Gymnasium ``VectorEnv`` (its ``VecEnv`` API differs: ``reset()`` returns only the
observations, seeds and options are set beforehand with ``seed()`` / ``set_options()``, ``step`` returns
``dones`` and a list of info dicts, spaces are the single vessel's), so this class implements SB3's API
directly on a :class:`~navsim.env.batch.BatchChannelEnv` with SAME_STEP auto-reset (SB3's semantics):

* ``infos[i]`` holds ``progress`` every step; when vessel i's episode ends also ``terminal_observation``
  (the clipped final observation), ``TimeLimit.truncated`` (``truncated and not terminated``: a completed
  segment or the time limit, so PPO/DQN bootstrap the value there), ``episode`` = ``{"r", "l", "t"}`` (what
  SB3's ``Monitor`` writes, so ``ep_rew_mean`` is logged without a Monitor) and ``episode_stats`` (the full
  statistics of :class:`~navsim.env.gym_env.ChannelEnv`);
* ``reset_infos[i]``: ``progress`` and ``start_waypoint`` of vessel i's latest episode start;
* ``seed(s)`` seeds the next ``reset()`` (the batch seed is drawn from ``numpy.random.default_rng(s)``:
  the same seed gives the same rollouts); ``set_options({"scenario": ...})`` (one dict, or one per vessel)
  re-assigns vessels' scenarios at the next reset, among those the batch was built with;
* ``env_is_wrapped(Monitor)`` is True (each vessel's infos carry Monitor's ``episode`` entry), any other
  wrapper False; ``get_attr`` / ``set_attr`` / ``env_method`` address the shared batch (see their docs).

Stable-Baselines3 is the optional extra ``navsim[sb3]``; importing this module without it raises
:class:`MissingExtraError`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from navsim.errors import NavsimError


class MissingExtraError(NavsimError, ImportError):
    """An optional dependency of navsim is not installed."""


try:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn
except ImportError as exc:  # pragma: no cover - exercised by a test that hides the package
    raise MissingExtraError(
        "navsim.env.sb3 needs Stable-Baselines3, the optional extra navsim[sb3]: pip install navsim[sb3]"
    ) from exc

from navsim.env.batch import BatchChannelEnv  # noqa: E402
from navsim.env.gym_env import (  # noqa: E402
    check_render_mode,
    episode_stats,
    single_action_space,
    single_observation_space,
)
from navsim.env.render import ChannelRenderer  # noqa: E402
from navsim.env.settings import ChannelEnvSettings  # noqa: E402
from navsim.env.vector_env import BatchCore  # noqa: E402
from navsim.errors import SimulationInputError  # noqa: E402

_OPTION_KEYS = ("scenario",)
_RENDER_MODES = ["rgb_array"]


class NavsimVecEnv(VecEnv):
    """N vessels of one Taichi batch as a Stable-Baselines3 ``VecEnv`` (see the module docstring).

    Args:
        num_envs: number of vessels N.
        settings: a :class:`~navsim.env.settings.ChannelEnvSettings` (``scenario`` may be a list mixed over
            vessels, as for :class:`~navsim.env.vector_env.ChannelVectorEnv`); default: its defaults.
        **overrides: fields of the settings by keyword (``NavsimVecEnv(4, channel="straight", seed=0)``).
        seed: seed of the first ``reset()`` (same as calling ``seed(seed)`` first); None: random.
    """

    def __init__(self, num_envs: int = 8, settings: ChannelEnvSettings | None = None, *, seed: int | None = None,
                 **overrides: Any):
        given = ChannelEnvSettings.build(settings, **overrides)
        self._render_mode = check_render_mode(given.render_mode, _RENDER_MODES)
        self._core = BatchCore(num_envs, given, autoreset=True)
        mode, dt, render_size, render_view_m = given.mode, given.dt, given.render_size, given.render_view_m
        self._shared: dict[str, Any] = {"render_mode": self._render_mode, "mode": mode, "dt": dt,
                                        "channel": self._core.channel, "vessel": self._core.vessel,
                                        "max_episode_steps": self._core.batch.max_episode_steps}
        super().__init__(self._core.n, single_observation_space(observation=given.observation),
                         single_action_space(rudder_set=given.rudder_set))
        self._shared.update(observation_space=self.observation_space, action_space=self.action_space)
        self._render_size = tuple(render_size)
        self._render_view_m = render_view_m
        self._renderer: ChannelRenderer | None = None
        self._rng = np.random.default_rng()
        self._actions: np.ndarray | None = None
        self._reset_done = False
        self._t_start = time.time()
        self.closed = False
        if seed is not None:
            self.seed(seed)

    # ------------------------------------------------------------------ SB3 VecEnv API
    def reset(self) -> np.ndarray:
        """Reset every vessel (using the pending ``seed()`` / ``set_options()``); returns (N, 7) observations."""
        self._check_open()
        if self._seeds[0] is not None:
            self._rng = np.random.default_rng(int(self._seeds[0]))
        if any(self._options):
            current = list(self._core.batch.vessel_scenarios)
            self._core.assign_scenarios([o.get("scenario", current[i]) for i, o in enumerate(self._options)])
        obs = self._core.reset(int(self._rng.integers(0, 2**31 - 1)), None)
        k, start = self._core.start_progress()
        self.reset_infos = [{"progress": float(p), "start_waypoint": int(w)} for p, w in zip(start, k, strict=True)]
        self._reset_seeds()
        self._reset_options()
        self._reset_done = True
        self._actions = None
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Check and store one rudder level per vessel (int array (N,)); ``step_wait`` applies them."""
        self._check_open()
        if not self._reset_done:
            raise SimulationInputError("call reset() before step()")
        self._actions = self._core.check_actions(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step the batch for 10 s; returns obs (N, 7) float32, rewards (N,) float32, dones (N,), infos."""
        if self._actions is None:
            raise SimulationInputError("step_wait() without step_async(actions)")
        obs, reward, term, trunc, final_obs, episode, progress = self._core.step(self._actions)
        self._actions = None
        dones = term | trunc
        infos: list[dict[str, Any]] = [{"progress": p} for p in progress.tolist()]
        ended = np.flatnonzero(dones)
        if len(ended):
            k, start = self._core.start_progress()
            elapsed = round(time.time() - self._t_start, 6)
            for i in ended.tolist():
                stats = episode_stats(episode, i)
                infos[i].update({"terminal_observation": final_obs[i],
                                 "TimeLimit.truncated": bool(trunc[i] and not term[i]),
                                 "episode": {"r": stats["return"], "l": stats["length"], "t": elapsed},
                                 "episode_stats": stats})
                self.reset_infos[i] = {"progress": float(start[i]), "start_waypoint": int(k[i])}
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        """Release the renderer and the batch (idempotent)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.closed = True

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        """Options for the next ``reset()``: ``{"scenario": name}`` for all vessels, or a list with one per vessel."""
        super().set_options(options)
        for opt in self._options:
            unknown = sorted(set(opt) - set(_OPTION_KEYS))
            if unknown:
                self._reset_options()
                raise SimulationInputError(f"unknown reset option(s) {unknown}; supported: {list(_OPTION_KEYS)}")

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Per-vessel values of ``attr_name``.

        ``scenario`` and ``segment_index`` are per vessel; ``render_mode``, ``mode``, ``dt``, ``channel``,
        ``vessel``, ``max_episode_steps``, the single spaces and anything set with :meth:`set_attr` are shared,
        and so are the public attributes of the :class:`BatchChannelEnv`. Others raise AttributeError.
        """
        idx = self._get_indices(indices)
        if attr_name == "scenario":
            names = self._core.batch.vessel_scenarios
            return [str(names[i]) for i in idx]
        if attr_name == "segment_index":
            seg = self._core.batch.segment_index
            return [int(seg[i]) for i in idx]
        if attr_name in self._shared:
            return [self._shared[attr_name] for _ in idx]
        if not attr_name.startswith("_") and hasattr(self._core.batch, attr_name):
            value = getattr(self._core.batch, attr_name)
            return [value for _ in idx]
        raise AttributeError(f"NavsimVecEnv has no per-vessel attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set a shared attribute (returned by :meth:`get_attr` for every vessel).

        The vessels share one Taichi batch and have no Python objects of their own, so ``indices`` must cover
        every vessel; scenarios change with ``set_options({"scenario": ...})`` and ``reset()``.
        """
        idx = list(self._get_indices(indices))
        if sorted(idx) != list(range(self.num_envs)):
            raise SimulationInputError("NavsimVecEnv.set_attr: vessels share one batch; set attributes for all "
                                       "of them (indices=None)")
        if attr_name in ("scenario", "segment_index") or attr_name.startswith("_"):
            raise SimulationInputError(f"NavsimVecEnv.set_attr cannot set {attr_name!r}")
        self._shared[attr_name] = value

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method "in each vessel's environment".

        ``render`` gives one frame per vessel (following it). A public method of the shared
        :class:`BatchChannelEnv` is called once and its result repeated per vessel; it must address every
        vessel (``indices=None``).
        """
        idx = list(self._get_indices(indices))
        if method_name == "render":
            return list(self._frames(idx))
        method = getattr(self._core.batch, method_name, None) if not method_name.startswith("_") else None
        if not callable(method):
            raise AttributeError(f"NavsimVecEnv has no per-vessel method {method_name!r}")
        if sorted(idx) != list(range(self.num_envs)):
            raise SimulationInputError(f"NavsimVecEnv.env_method({method_name!r}) acts on the whole batch; call it "
                                       "with indices=None")
        result = method(*method_args, **method_kwargs)
        return [result for _ in idx]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """True for SB3's ``Monitor`` (the infos carry its ``episode`` entry), False for any other wrapper."""
        wrapped = isinstance(wrapper_class, type) and issubclass(Monitor, wrapper_class)
        return [wrapped for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One (H, W, 3) uint8 frame per vessel (``render_mode="rgb_array"``), else Nones."""
        if self._render_mode is None:
            return [None] * self.num_envs
        return self._frames(range(self.num_envs))

    # ------------------------------------------------------------------ extras
    @property
    def batch(self) -> BatchChannelEnv:
        """The underlying Taichi batch."""
        return self._core.batch

    def _frames(self, indices: Sequence[int] | range) -> list[np.ndarray]:
        self._check_open()
        if self._render_mode is None:
            raise SimulationInputError("this NavsimVecEnv was built with render_mode=None; pass "
                                       "render_mode='rgb_array'")
        if self._renderer is None:
            w, h = self._render_size
            self._renderer = ChannelRenderer(self._core.channel, self._core.vessel.loa_m, self._core.vessel.beam_m,
                                             width=int(w), height=int(h), view_m=self._render_view_m)
        poses = self._core.poses()
        return [self._renderer.render(poses, focus=int(i)) for i in indices]

    def _check_open(self) -> None:
        if self.closed:
            raise SimulationInputError("this NavsimVecEnv was closed")
