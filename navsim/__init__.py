"""navsim: batched fast-time ship-maneuvering simulation (Taichi) and the paper's RL problem."""

__version__ = "0.1.0"
