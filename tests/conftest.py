"""Shared fixtures: Taichi is initialised once per test session on the CPU backend (never re-initialised)."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("NAVSIM_ARCH", "cpu")


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    from navsim.runtime import ensure_init

    return ensure_init("cpu")
