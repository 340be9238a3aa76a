"""navsim: batched fast-time ship-maneuvering simulation (Taichi) and the paper's RL problem.

Importing navsim registers the Gymnasium environment ``navsim/Channel-v0`` (cheap: Taichi starts only when
an environment or simulator is built).
"""

from navsim.env import registration as _registration  # noqa: F401  (registers navsim/Channel-v0)

__version__ = "0.1.0"
