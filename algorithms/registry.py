"""The learner registry: names to learner classes, built-ins plus third-party entry points.

Built-ins are imported lazily (torch and scikit-learn load only when their learner is used). Third-party
learners register through the ``navsim.learners`` entry-point group, e.g. in their pyproject::

    [project.entry-points."navsim.learners"]
    my-algo = "my_package.module:MyLearner"
"""

from __future__ import annotations

import importlib
import importlib.util
from importlib.metadata import entry_points
from typing import Any

from channels.errors import NavsimError

ENTRY_POINT_GROUP = "navsim.learners"

BUILTIN = {
    "fqi": ("algorithms.fqi:FittedQIteration", "fitted Q iteration with Extra-Trees (Ernst et al. 2005)"),
    "q-learning": ("algorithms.qlearning:TabularQLearning", "tabular Q-learning on a discretised state"),
    "apex-dqn": ("algorithms.apex.learner:ApexDQN", "Ape-X DQN: async actors, prioritized replay (the paper's)"),
    "ppo": ("algorithms.ppo:PPO", "proximal policy optimization (Schulman et al. 2017), the paper's baseline"),
    "autopilot": ("algorithms.autopilot:Autopilot", "line-of-sight PD track-keeping autopilot, gains searched"),
    "sb3-dqn": ("algorithms.sb3_peers:SB3DQN", "Stable-Baselines3 DQN through the SB3 adapter (an outside peer)"),
    "sb3-ppo": ("algorithms.sb3_peers:SB3PPO", "Stable-Baselines3 PPO through the SB3 adapter (an outside peer)"),
}


class UnknownAlgorithmError(NavsimError):
    pass


def _entry_points() -> dict[str, object]:
    try:
        return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}
    except Exception:  # noqa: BLE001 - a broken third-party distribution must not break the built-ins
        return {}


def available() -> dict[str, str]:
    """Name -> one-line description of every registered learner whose module can be found."""
    out = {}
    for name, (target, description) in BUILTIN.items():
        module = target.split(":")[0]
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:
            found = False
        if found:
            out[name] = description
    for name, ep in _entry_points().items():
        out.setdefault(name, f"(plugin) {ep.value}")
    return out


def get_learner_class(name: str):
    """The learner class registered under ``name``; an unknown name lists the known ones."""
    if name in BUILTIN and name in available():
        module, cls = BUILTIN[name][0].split(":")
        return getattr(importlib.import_module(module), cls)
    eps = _entry_points()
    if name in eps:
        return eps[name].load()
    raise UnknownAlgorithmError(f"unknown algorithm {name!r}; known: {', '.join(sorted(available()))}")


def build_learner(resolved: Any, vessel: Any = None) -> Any:
    """The run's learner (an :class:`algorithms.base.Learner`), untrained (``resolved``: an
    :class:`algorithms.run_config.ResolvedConfig`; its rudder levels are fractions of the run's vessel's maximum
    angle; ``vessel``: that :class:`navsim.vessels.Vessel` when already loaded, else loaded from the run's setting)."""
    from navsim.env.batch import LearnerEnvInfo
    from navsim.vessels import load_vessel

    cls = get_learner_class(resolved.algo)
    ship = vessel if vessel is not None else load_vessel(resolved.run.vessel)
    info = LearnerEnvInfo.for_observation(resolved.run.observation, resolved.run.rudder_set,
                                          max_rudder_angle_rad=ship.max_angle_rad)
    return cls(info, resolved.algo_config, resolved.run.seed, resolved.run)
