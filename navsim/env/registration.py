"""Gymnasium registration of ``navsim/Channel-v0`` (idempotent: importing or calling twice is harmless).

``gym.make("navsim/Channel-v0", **kwargs)`` builds :class:`navsim.env.gym_env.ChannelEnv` (one vessel);
``gym.make_vec("navsim/Channel-v0", num_envs=N, **kwargs)`` builds the native
:class:`navsim.env.vector_env.ChannelVectorEnv` (one Taichi batch of N vessels, SAME_STEP auto-reset), not a
SyncVectorEnv of single environments. No ``max_episode_steps`` is registered: the environment applies its
own time limit (``max_episode_steps`` keyword; 100 actions in segment mode, 1500 in full-channel mode), so
``gym.make`` adds no TimeLimit wrapper unless asked to. ``vectorization_mode="sync"`` (a SyncVectorEnv of
single environments) gives the same info layout, N times slower; ``"async"`` needs
``vector_kwargs={"context": "spawn"}``, as a process forked after Taichi's initialisation hangs.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "navsim/Channel-v0"
ENTRY_POINT = "navsim.env.gym_env:ChannelEnv"
VECTOR_ENTRY_POINT = "navsim.env.vector_env:ChannelVectorEnv"


def register_envs() -> None:
    """Register ``navsim/Channel-v0`` with gymnasium unless it already is (safe to call any number of times)."""
    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT)


register_envs()

__all__ = ["ENV_ID", "register_envs"]
