"""A memory cap for tests that feed navsim a memory bomb: a missing bound fails fast with MemoryError.

``with memory_cap():`` lowers the process's data limit (RLIMIT_DATA: heap and private anonymous mappings, which is
what numpy, zlib and Python allocate; Linux >= 4.7 counts mmap too) to the current data size plus ``margin_bytes``
and restores the old limit afterwards. Address-space limits (RLIMIT_AS) are not used: Taichi and torch reserve
large virtual ranges they never touch. Where the platform has no such limit (not Linux), the block runs uncapped.
The ``memory_cap`` fixture gives the same as a pytest fixture (``def test_x(capped_memory): ...``).
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

import pytest

GIB = 1024 ** 3

__all__ = ["GIB", "capped_memory", "current_data_bytes", "memory_cap"]


def current_data_bytes() -> int | None:
    """The process's data size (``VmData`` of /proc/self/status, bytes), or None where it is unknown."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmData:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


@contextlib.contextmanager
def memory_cap(margin_bytes: int = GIB) -> Iterator[int | None]:
    """Inside the block the process may allocate at most ``margin_bytes`` more (yields the cap in bytes, or None
    when it cannot be set here); the previous soft limit is restored on leaving, also after an exception."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        yield None
        return
    used = current_data_bytes()
    if used is None or not sys.platform.startswith("linux"):
        yield None
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_DATA)
    cap = used + margin_bytes
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    if soft != resource.RLIM_INFINITY:
        cap = min(cap, soft)
    resource.setrlimit(resource.RLIMIT_DATA, (cap, hard))
    try:
        yield cap
    finally:
        resource.setrlimit(resource.RLIMIT_DATA, (soft, hard))


@pytest.fixture
def capped_memory() -> Iterator[int | None]:
    """The test body runs under :func:`memory_cap` (1 GiB above the memory in use when it starts)."""
    with memory_cap() as cap:
        yield cap
