"""Figure functions: each draws from saved or freshly computed data, never from constants."""
