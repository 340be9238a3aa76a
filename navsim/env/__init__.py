"""The paper's RL problem: the batched segmented-episode environment and its Gymnasium faces."""

from navsim.env.batch import EPISODE_KEYS, BatchChannelEnv, EnvSpec
from navsim.env.spec import N_ACTIONS, OBS_DIM, OBS_NAMES, RUDDER_LEVELS

__all__ = ["BatchChannelEnv", "EnvSpec", "EPISODE_KEYS", "N_ACTIONS", "OBS_DIM", "OBS_NAMES", "RUDDER_LEVELS"]
