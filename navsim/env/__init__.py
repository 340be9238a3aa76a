"""The paper's RL problem: the batched segmented-episode environment and its Gymnasium faces.

Attributes are imported lazily, so ``import navsim`` (which registers ``navsim/Channel-v0`` with Gymnasium)
does not start Taichi.
"""

from importlib import import_module

_LAZY = {
    "BatchChannelEnv": "navsim.env.batch", "LearnerEnvInfo": "navsim.env.batch", "EPISODE_KEYS": "navsim.env.batch",
    "N_ACTIONS": "navsim.env.spec", "OBS_DIM": "navsim.env.spec", "OBS_NAMES": "navsim.env.spec",
    "RUDDER_LEVELS": "navsim.env.spec",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'navsim.env' has no attribute {name!r}")
