"""The settings shared by the three Gymnasium / SB3 faces of the environment, in one frozen dataclass.

:class:`~navsim.env.gym_env.ChannelEnv` (one vessel), :class:`~navsim.env.vector_env.ChannelVectorEnv` and
:class:`~navsim.env.sb3.NavsimVecEnv` (N vessels) each take ``settings: ChannelEnvSettings | None = None``
plus keyword overrides of its fields (so ``gym.make("navsim/Channel-v0", channel=..., scenario=...)`` keeps
working), and build their :class:`~navsim.env.batch.BatchChannelEnv` through :meth:`ChannelEnvSettings.batch_env`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from channels.loader import load_channel
from channels.model import Channel
from channels.scenarios import Scenario
from navsim.env.batch import BatchChannelEnv
from navsim.env.spec import COLLISION_PENALTY, DEFAULT_OBSERVATION, DEFAULT_RUDDER_SET, REWARD_K
from navsim.errors import SimulationInputError
from navsim.physics.confined import RESTRICTED_TERMS, PhysicsTerms
from navsim.timing import TRAIN_DT_S
from navsim.vessels import Vessel, load_vessel


@dataclass(frozen=True)
class ChannelEnvSettings:
    """Settings of a Gymnasium face of the environment (paper Section III; defaults: the paper's training).

    Args:
        channel: a built-in channel name (``porto-sudeste``, ``s-curve``, ``straight``), a channel file path or
            a :class:`Channel`.
        scenario: a scenario name (``E08``, ``F04``, ``calm``, ...), a scenario file or a :class:`Scenario`; the
            vector faces also take a sequence (vessel i sails ``scenario[i % len]``). The straight and
            S-curve channels have no tidal pattern: use a scenario without current there.
        mode: ``"segment"`` (training episodes of two path segments from a random way-point, paper III-B) or
            ``"full"`` (from ``start_waypoint``, default the entrance, to the channel end).
        dt: RK4 integration step in s (2 s in training, 0.1 s in evaluation; paper IV-C).
        render_mode: None or ``"rgb_array"``.
        max_episode_steps: time limit in 10 s actions (default 100 in segment mode, 1500 in full mode).
        vessel: a vessel name or :class:`Vessel`. reward_k: K of Eqs. 7-9. collision_penalty: Eq. 10.
        checks_per_action: geometry checks per action. start_waypoint: first way-point in full mode.
        precision: ``"float32"`` or ``"float64"``.
        render_size: (width, height) of rendered frames in pixels.
        render_view_m: width (m) of the rendered window that follows the vessel; None shows the whole channel.
        observation: the observation set, ``"paper"`` (Box(7,), the default) or ``"extended"`` (Box(14,),
            :data:`navsim.env.spec.EXTENDED_OBS_NAMES`).
        rudder_set: the discrete rudder levels, ``"paper"`` (Discrete(5), the default) or ``"hard-over"``
            (Discrete(7): the paper's five, then -100 % and +100 %).
        physics: the restricted-water terms (:class:`navsim.physics.confined.PhysicsTerms`, all on by default;
            ``PAPER_TERMS`` is the paper's model). grounding: an under-keel clearance <= 0 ends the episode.
    """

    channel: str | Channel = "porto-sudeste"
    scenario: str | Scenario | Sequence[str | Scenario] = "E08"
    mode: str = "segment"
    dt: float = TRAIN_DT_S
    render_mode: str | None = None
    max_episode_steps: int | None = None
    vessel: str | Vessel = "suezmax"
    reward_k: float = REWARD_K
    collision_penalty: float = COLLISION_PENALTY
    checks_per_action: int = 1
    start_waypoint: int = 0
    precision: str = "float32"
    render_size: tuple[int, int] = (480, 480)
    render_view_m: float | None = 3000.0
    observation: str = DEFAULT_OBSERVATION
    rudder_set: str = DEFAULT_RUDDER_SET
    physics: PhysicsTerms = RESTRICTED_TERMS
    grounding: bool = True

    @classmethod
    def build(cls, settings: ChannelEnvSettings | None = None, **overrides: Any) -> ChannelEnvSettings:
        """``settings`` (default: the defaults) with the keyword ``overrides`` of its fields applied."""
        base = cls() if settings is None else settings
        if not isinstance(base, cls):
            raise SimulationInputError(f"settings must be a ChannelEnvSettings, got {type(base).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise SimulationInputError(f"unknown environment setting(s) {unknown}; known: {sorted(names)}")
        return dataclasses.replace(base, **overrides) if overrides else base

    def as_kwargs(self) -> dict[str, Any]:
        """The fields as keyword arguments (e.g. a Gymnasium ``EnvSpec.kwargs``), values not copied."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def loaded(self) -> ChannelEnvSettings:
        """The same settings with ``channel`` and ``vessel`` loaded into :class:`Channel` / :class:`Vessel`."""
        channel = self.channel if isinstance(self.channel, Channel) else load_channel(self.channel)
        vessel = self.vessel if isinstance(self.vessel, Vessel) else load_vessel(self.vessel)
        return dataclasses.replace(self, channel=channel, vessel=vessel)

    def batch_env(self, n_vessels: int, scenarios: Sequence[str | Scenario], *, autoreset: bool,
                  mode: str | None = None, start_waypoint: int | None = None) -> BatchChannelEnv:
        """The :class:`BatchChannelEnv` of these settings for ``n_vessels`` sailing ``scenarios`` (``mode`` and
        ``start_waypoint`` default to the settings' own)."""
        return BatchChannelEnv(self.channel, list(scenarios), n_vessels, vessel=self.vessel,
                               mode=self.mode if mode is None else mode, dt=self.dt,
                               checks_per_action=self.checks_per_action, reward_k=self.reward_k,
                               collision_penalty=self.collision_penalty, max_episode_steps=self.max_episode_steps,
                               autoreset=autoreset,
                               start_waypoint=self.start_waypoint if start_waypoint is None else start_waypoint,
                               precision=self.precision, observation=self.observation,
                               rudder_set=self.rudder_set, physics=self.physics, grounding=self.grounding)
