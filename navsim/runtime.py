"""The one place that calls ``ti.init`` (once per process).

Taichi invalidates every field, ndarray and kernel when ``ti.init`` runs again, and a process forked after
``ti.init`` hangs (both observed with Taichi 1.7.4 on this code), so the runtime is initialised lazily, once,
and a second request with different settings is an error instead of a silent re-init.

Environment overrides: ``NAVSIM_ARCH`` (cpu|cuda), ``NAVSIM_THREADS`` (CPU threads).
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from navsim.errors import RuntimeConfigError

# Taichi prints a banner on import and on ti.init; send it to stderr so stdout stays clean (--json output).
# TI_ENABLE_PYBUF=0 keeps Taichi from treating the redirected stdout as a notebook shell.
os.environ.setdefault("TI_ENABLE_PYBUF", "0")
with contextlib.redirect_stdout(sys.stderr):
    import taichi as ti

_ARCHES = ("cpu", "cuda")


@dataclass(frozen=True)
class RuntimeConfig:
    """How Taichi was initialised in this process."""

    arch: str
    cpu_threads: int


_active: RuntimeConfig | None = None


def _cache_dir() -> str:
    root = os.environ.get("NAVSIM_CACHE_DIR") or str(Path.home() / ".cache" / "navsim" / "taichi")
    Path(root).mkdir(parents=True, exist_ok=True)
    return root


def ensure_init(arch: str | None = None, cpu_threads: int | None = None) -> RuntimeConfig:
    """Initialise Taichi once; later calls return the active config.

    ``arch=None`` means "whatever is active, else ``NAVSIM_ARCH`` or cpu". Asking for a different arch after
    initialisation raises :class:`RuntimeConfigError` (a new process is needed).
    """
    global _active
    requested_arch = arch or os.environ.get("NAVSIM_ARCH")
    if _active is not None:
        if requested_arch is not None and requested_arch != _active.arch:
            raise RuntimeConfigError(
                f"Taichi is already initialised with arch={_active.arch!r} in this process; "
                f"arch={requested_arch!r} needs a new process (ti.init runs once per process)"
            )
        return _active
    requested_arch = requested_arch or "cpu"
    if requested_arch not in _ARCHES:
        raise RuntimeConfigError(f"unknown arch {requested_arch!r}; choose one of {', '.join(_ARCHES)}")
    threads = cpu_threads or int(os.environ.get("NAVSIM_THREADS", "0")) or (os.cpu_count() or 1)
    if requested_arch == "cuda" and not cuda_available():
        raise RuntimeConfigError(_NO_CUDA)  # before ti.init: the process can still start on the CPU

    ti_arch = ti.cpu if requested_arch == "cpu" else ti.cuda
    with contextlib.redirect_stdout(sys.stderr):
        ti.init(
        arch=ti_arch,
            default_fp=ti.f32,
            cpu_max_num_threads=threads,
            offline_cache=True,
            offline_cache_file_path=_cache_dir(),
            log_level=ti.WARN,
            random_seed=0,
        )
    actual = "cuda" if ti.lang.impl.current_cfg().arch == ti.cuda else "cpu"
    if actual != requested_arch:  # cuda_available() said yes, but ti.init still fell back
        raise RuntimeConfigError(f"{_NO_CUDA} (Taichi fell back to {actual!r})")
    _active = RuntimeConfig(arch=actual, cpu_threads=threads)
    return _active


_NO_CUDA = ("arch 'cuda' was requested but no CUDA GPU or CUDA driver was found on this machine; "
            "use --arch cpu (or NAVSIM_ARCH=cpu)")


def cuda_available() -> bool:
    """Whether Taichi finds a CUDA driver and GPU on this machine (asked before ``ti.init``, without its warnings)."""
    from taichi.lang.misc import is_arch_supported

    with contextlib.redirect_stdout(sys.stderr):
        ti.set_logging_level(ti.ERROR)  # "libcuda.so lib not found" is the answer here, not a warning
        try:
            return bool(is_arch_supported(ti.cuda))
        finally:
            ti.set_logging_level(ti.WARN)


def serial_launch(n_items: int) -> bool:
    """Whether a kernel's loop over ``n_items`` runs serially: for one item, or when the runtime has one CPU
    thread (a parallel loop's dispatch cost never pays off there; see docs/design_notes.md, "Kernel launches").
    """
    config = ensure_init()
    return config.arch == "cpu" and (n_items <= 1 or config.cpu_threads <= 1)


class PreparedLaunch:
    """A Taichi kernel launched again and again with the same array arguments, without Taichi's per-call argument
    handling.

    Builds the launch context once and, per call, sets only the scalars (and the ``ti.ndarray`` arguments) and
    launches; CPU only, a call with other array objects prepares again, and it falls back to the plain call where the
    Taichi 1.7 internals are missing. Why: see docs/design_notes.md, "Kernel launches".
    """

    def __init__(self, kernel_fn: Any) -> None:
        self.kernel_fn = kernel_fn
        self._arrays: tuple[Any, ...] | None = None
        self._launch: Any = None

    def __call__(self, *args: Any) -> None:
        arrays = tuple(a for a in args if not isinstance(a, (int, float, np.generic)))
        if self._launch is None or len(arrays) != len(self._arrays) or any(
                a is not b for a, b in zip(arrays, self._arrays, strict=True)):
            self._launch = self._prepare(args)
            self._arrays = arrays
        if self._launch is False:
            self.kernel_fn(*args)
            return
        ctx, scalars, launch = self._launch
        for index, setter in scalars:
            setter((index,), args[index])
        launch(ctx)

    def _prepare(self, args: tuple[Any, ...]) -> Any:
        if ti.lang.impl.current_cfg().arch != ti.cpu:  # a GPU launch copies host arrays per call: the plain call
            return False
        try:
            kernel = self.kernel_fn._primal
            key = kernel.ensure_compiled(*args)
            t_kernel = kernel.compiled_kernels[key]
            ctx = t_kernel.make_launch_context()
            scalars = []
            ndarrays = []
            for i, v in enumerate(args):
                if isinstance(v, ti.lang._ndarray.Ndarray):  # set again at every launch (it does not persist)
                    ndarrays.append(((i,), v.arr))
                elif isinstance(v, np.ndarray):
                    if not v.flags.c_contiguous:
                        return False
                    ctx.set_arg_external_array_with_shape((i,), int(v.ctypes.data), v.nbytes, v.shape, 0)
                elif isinstance(v, float):
                    scalars.append((i, lambda index, value, c=ctx: c.set_arg_float(index, float(value))))
                elif isinstance(v, int):
                    scalars.append((i, lambda index, value, c=ctx: c.set_arg_int(index, int(value))))
                else:
                    return False
            prog = ti.lang.impl.get_runtime().prog
            compiled = prog.compile_kernel(prog.config(), prog.get_device_caps(), t_kernel)
        except (AttributeError, KeyError, TypeError):  # another Taichi's internals: the plain call
            return False
        set_ndarray = ctx.set_arg_ndarray

        def launch(c: Any) -> None:
            for index, arr in ndarrays:
                set_ndarray(index, arr)
            prog.launch_kernel(compiled, c)

        return ctx, scalars, launch


def active() -> RuntimeConfig | None:
    """The active runtime config, or None before initialisation."""
    return _active


__all__ = ["ti", "ensure_init", "active", "cuda_available", "PreparedLaunch", "RuntimeConfig", "serial_launch"]
