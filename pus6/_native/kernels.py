"""The compiled loop's generated C kernels: written, compiled and loaded once per source version.

The plant's RK4 step, the twist-coordinate terms of the dynamics and the plant's acceleration
and lumped uncertainty from them take half of a compiled sample in numba.
:mod:`pus6.codegen.loop` generates them as C from the very kernels the loop otherwise calls in
numba (same operations, same bits); here that C is compiled with the system's C
compiler into a shared library, kept in a cache folder named by a hash of pus6's sources and
the installed CasADi, and loaded with ctypes. :mod:`pus6.sim.compiled.c_call` calls its functions
from the numba loop by address.

Where the kernels cannot be had (no C compiler, no CasADi, a failed build, or
``PUS6_NATIVE_KERNELS=0``), :func:`native_kernels` returns None, says why once on the ``pus6``
logger, and the loop runs its numba kernels: the same results, slower.

Cache folder: ``PUS6_CACHE_DIR`` if set, else ``__pycache__`` beside this file (where numba keeps
its cache too) if writable, else ``<tmp>/pus6-<user>``. Compiler: ``CC`` if set, else ``cc``.
"""

from __future__ import annotations

import ctypes
import functools
import getpass
import hashlib
import importlib.util
import logging
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .call import POINTER_SLOTS, WORK_SIZE

__all__ = ["NativeKernels", "native_kernels", "unavailable_reason", "kernel_addresses", "ready_kernel_addresses",
           "kernels_name", "NO_KERNELS", "LIBRARY", "writable_folder"]

#: The library's file name in its cache folder.
LIBRARY = "libpus6loop.so"
#: Generated functions, per Euler-rate map, in the order of :meth:`NativeKernels.addresses`.
#: ``loop_rk4_step`` is the batch integrator's (:func:`pus6.model.dynamics.integrate_held_batch`),
#: ``loop_coupled_drive_substep`` the child's under drives (:func:`pus6.interaction.kernels.coupled_drive_rk4`),
#: ``loop_coupled_step`` the child's without (:func:`pus6.interaction.kernels.coupled_rk4_from`).
KERNELS = ("loop_terms", "loop_held_step", "loop_record", "loop_drive_substep", "loop_rk4_step",
           "loop_coupled_drive_substep", "loop_coupled_step")
#: ``addresses`` for the loop when the numba kernels run.
NO_KERNELS = np.zeros(len(KERNELS), dtype=np.int64)

_PACKAGE = Path(__file__).resolve().parents[1]  # pus6/ (or a renamed copy of it)
_log = logging.getLogger("pus6")


@dataclass(frozen=True)
class NativeKernels:
    """The loaded library (kept alive here) and where it lies."""

    library: ctypes.CDLL
    path: Path

    def addresses(self, exact: bool) -> np.ndarray:
        """Addresses of :data:`KERNELS` for the Euler-rate map ``exact``, as the loop takes them."""
        tag = "exact" if exact else "paper"
        return np.array([_address(self.library, f"{name}_{tag}") for name in KERNELS], dtype=np.int64)


def _address(library: ctypes.CDLL, name: str) -> int:
    return ctypes.cast(getattr(library, name), ctypes.c_void_p).value


def native_kernels() -> NativeKernels | None:
    """The generated C kernels of this version of pus6, built on first use; None where they
    cannot be had (:func:`unavailable_reason` says why)."""
    kernels, _ = _load()
    return kernels


def kernel_addresses(exact: bool) -> np.ndarray:
    """What :func:`pus6.sim.compiled.loop.run_samples` takes as ``native`` in this process: the
    addresses of :data:`KERNELS` for the map ``exact``, or :data:`NO_KERNELS`. Only valid in
    the process that asked (never store or send them)."""
    kernels = native_kernels()
    return NO_KERNELS if kernels is None else kernels.addresses(exact)


def kernels_name() -> str:
    """``"generated C"`` or ``"numba"``: what computes the compiled loop's dynamics here."""
    return "numba" if native_kernels() is None else "generated C"


def unavailable_reason() -> str:
    """Why :func:`native_kernels` is None ("" when it is not)."""
    return _load()[1]


@functools.cache
def _load() -> tuple[NativeKernels | None, str]:
    if os.environ.get("PUS6_NATIVE_KERNELS", "1") == "0":
        return None, "PUS6_NATIVE_KERNELS=0"
    try:
        path = _built_library()
        library = ctypes.CDLL(str(path))
        _check_sizes(library)
        return NativeKernels(library, path), ""
    except (OSError, RuntimeError, ImportError, subprocess.SubprocessError) as exc:
        reason = " ".join(str(exc).split())[:500]
        _log.warning("pus6: the compiled loop runs its numba kernels (slower, same results): %s", reason)
        return None, reason


def ready_kernel_addresses(exact: bool) -> np.ndarray:
    """:func:`kernel_addresses` if the library is already at hand (loaded in this process, or built
    for this source version in the cache folder), else :data:`NO_KERNELS`: never builds it, so a
    caller that would only gain speed (the single :meth:`pus6.Mechanism.integrate_held`) never waits
    a minute for the compiler, nor runs it inside a foreign FMU host."""
    if _load.cache_info().currsize or _library_ready():
        return kernel_addresses(exact)
    return NO_KERNELS


@functools.cache
def _library_ready() -> bool:
    """Whether this source version's library is in the cache folder (checked once per process)."""
    try:
        return _library_path().is_file()
    except (OSError, RuntimeError, ImportError):
        return False


def _library_path() -> Path:
    """Where this source version's library lies in the cache folder (built or not): a folder named by a
    hash of pus6's sources and the installed CasADi."""
    casadi = importlib.util.find_spec("casadi")  # not imported: 0.2 s, only needed to build
    if casadi is None or casadi.origin is None:
        raise ImportError("CasADi is not installed")
    installed = os.stat(casadi.origin)  # a new CasADi, a new library
    digest = hashlib.sha256(f"{casadi.origin} {installed.st_size} {installed.st_mtime_ns}".encode())
    for source in sorted(_PACKAGE.rglob("*.py")):
        digest.update(str(source.relative_to(_PACKAGE)).encode() + source.read_bytes())
    return _cache_root() / f"loop-kernels-{digest.hexdigest()[:16]}" / LIBRARY


def _built_library() -> Path:
    """The cached library of this source version, compiled into the cache folder if missing."""
    path = _library_path()
    if path.is_file():
        return path
    folder, root = path.parent, path.parent.parent
    compiler = os.environ.get("CC", "cc")
    if shutil.which(compiler) is None:
        raise RuntimeError(f"no C compiler {compiler!r} found (set CC)")
    staging = Path(tempfile.mkdtemp(prefix=folder.name + "-", dir=root))
    try:
        source = _generated_loop_source(staging)
        # -ffp-contract=off: no fused multiply-adds, so that every operation rounds as in numba.
        command = [compiler, "-std=c99", "-O1", "-ffp-contract=off", "-fPIC", "-shared", "-o",
                   str(staging / LIBRARY), str(source), "-lm"]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"{' '.join(command)} failed: {result.stderr.strip()}")
        try:
            staging.rename(folder)
        except OSError:  # built at the same time by another process: keep theirs
            pass
        # Remove earlier source versions' libraries; a staging folder (a "-" after the hash) may
        # be another process's build under way.
        for stale in root.glob("loop-kernels-*"):
            if stale != folder and "-" not in stale.name[len("loop-kernels-"):]:
                shutil.rmtree(stale, ignore_errors=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return folder / LIBRARY


def _generated_loop_source(folder: Path) -> Path:
    """Write the C of the loop kernels into ``folder`` and return the ``.c`` file's path.

    The code generator (:mod:`pus6.codegen`, ``loop``) sits above the loops, beside the FMUs, and
    evaluates the kernels as plain Python: it runs as its own command in a child process, as it
    would for the FMUs, and this module depends on the C it writes, not on its code.
    """
    # This package's own generator, found first on the path: a renamed copy of pus6 (the pythonfmu FMUs
    # bundle one) must not run the generator of another pus6 installed beside it, whose kernels may differ.
    command = [sys.executable, "-m", f"{_PACKAGE.name}.codegen", "--out", str(folder), "--fmus", "loop"]
    path = os.pathsep.join(filter(None, (str(_PACKAGE.parent), os.environ.get("PYTHONPATH"))))
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": path}
    result = subprocess.run(command, env=env, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"code generation failed:\n{result.stderr.strip()}")
    return folder / "loop_generated.c"


def writable_folder(candidates: Sequence[Path]) -> Path | None:
    """The first of ``candidates`` that exists or can be made and that this process can write to, or None."""
    for folder in candidates:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK):
            return folder
    return None


def _cache_root() -> Path:
    configured = os.environ.get("PUS6_CACHE_DIR")
    candidates = [Path(configured)] if configured else [
        Path(__file__).resolve().parent / "__pycache__", Path(tempfile.gettempdir()) / f"pus6-{getpass.getuser()}",
    ]
    root = writable_folder(candidates)
    if root is None:
        raise RuntimeError(f"no writable cache folder among {', '.join(map(str, candidates))} (set PUS6_CACHE_DIR)")
    return root


def _check_sizes(library: ctypes.CDLL) -> None:
    """Refuse a library whose functions need more pointers or work than the loop provides."""
    for name in KERNELS:
        for tag in ("exact", "paper"):
            sizes = [ctypes.c_longlong() for _ in range(4)]
            getattr(library, f"{name}_{tag}_work")(*(ctypes.byref(s) for s in sizes))
            n_arg, n_res, n_iw, n_w = (s.value for s in sizes)
            if max(n_arg, n_res) > POINTER_SLOTS or n_iw > 0 or n_w > WORK_SIZE:
                raise RuntimeError(f"{name}_{tag} needs {n_arg}/{n_res} pointers, {n_iw} integers and {n_w} "
                                   f"reals of work, more than the loop's {POINTER_SLOTS} and {WORK_SIZE}")
