"""Ape-X DQN (Horgan et al. 2018) as the paper uses it (Section III-E, Fig. 7, Algorithms 1 and 2)."""
