"""Channel definitions, scenario tables and their loaders: pure data and validation (no Taichi, no torch)."""
