# pus6 FMU bootstrap, prepended by build_fmu.py to each slave script. Not imported on its own.
#
# The FMU carries its own copy of pus6 as the package PUS6_PACKAGE (pus6_<tag>, the tag a hash
# of the sources), so it never uses a pus6 the host or another FMU imported. That copy is
# placed once in a persistent cache folder (PUS6_FMU_CACHE, default ~/.cache/pus6/fmu; the
# temporary folder where that cannot be written) and imported from there: numba then keeps its
# compiled kernels between runs instead of recompiling them from every fresh unzip folder, and
# the copy outlives the unzip folder of the FMU that imported it.
#
# It also does two things pythonfmu 0.7.0 does not (docs/fmu.md, "Python FMUs: requirements"):
# it says on stderr why the FMU cannot start when a package is missing (pythonfmu drops the
# message unless logging is on), and it makes the host's exit safe (see _pus6_safe_exit).
import ctypes as _ctypes
import importlib as _importlib
import os as _os
import pathlib as _pathlib
import shutil as _shutil
import sys as _sys
import tempfile as _tempfile

PUS6_PACKAGE = "__PUS6_PACKAGE__"
#: Third-party packages the FMU imports from the Python it runs in (docs/fmu.md).
PUS6_FMU_REQUIRES = ("numpy", "numba", "tomli_w") + (("tomli",) if _sys.version_info < (3, 11) else ())


def _pus6_cache_root() -> _pathlib.Path:
    """The folder of this FMU's lasting pus6 copy (made on first use): in ``PUS6_FMU_CACHE``
    (default ``~/.cache/pus6/fmu``), else, where that cannot be written (a read-only home), in
    the temporary folder; the bundled copy if neither can be (that one goes with the unzip
    folder, so another FMU loaded in the process after this one is freed finds it gone)."""
    bundled = _pathlib.Path(__file__).resolve().parent / PUS6_PACKAGE
    default = _pathlib.Path.home() / ".cache" / "pus6" / "fmu"
    for base in (_pathlib.Path(_os.environ.get("PUS6_FMU_CACHE", default)),
                 _pathlib.Path(_tempfile.gettempdir()) / "pus6-fmu-cache"):
        root = base / PUS6_PACKAGE
        if (root / PUS6_PACKAGE / "__init__.py").exists():
            return root
        try:
            root.parent.mkdir(parents=True, exist_ok=True)
            staging = _pathlib.Path(_tempfile.mkdtemp(prefix=PUS6_PACKAGE, dir=root.parent))
            _shutil.copytree(bundled, staging / PUS6_PACKAGE)
            try:
                staging.rename(root)  # atomic: a concurrent FMU either wins or finds it complete
            except OSError:
                _shutil.rmtree(staging, ignore_errors=True)
            return root
        except OSError:
            continue
    return bundled.parent


def _pus6_import_or_say_why() -> None:
    """Import the FMU's dependencies and its pus6 copy; on failure write the reason to stderr.

    pythonfmu reports a failed ``fmi2Instantiate`` only through the FMI logger, and only when
    the host turned logging on; otherwise the host sees a bare NULL. The exception is raised
    again, so that pythonfmu still fails the instantiation (and logs it when logging is on).
    """
    for name in (*PUS6_FMU_REQUIRES, PUS6_PACKAGE):
        try:
            _importlib.import_module(name)
        except BaseException as exc:
            script = _pathlib.Path(__file__).name
            message = (
                f"pus6 FMU ({script}): cannot start: {type(exc).__name__}: {exc}. "
                f"The FMU runs in the Python of {_sys.prefix} (version {_sys.version.split()[0]}), which must "
                f"import {', '.join(PUS6_FMU_REQUIRES)} (set PYTHONPATH to the site-packages that has them; "
                f"see docs/fmu.md)\n"
            )
            _os.write(2, message.encode())
            raise


def _pus6_safe_exit() -> None:
    """Make the process exit of a host that loaded this FMU's library clean (Linux).

    pythonfmu 0.7.0 keeps the interpreter state in a static ``std::shared_ptr`` of the FMU's
    library and releases it twice at exit: once in its C++ static destructor (an exit handler
    of the process) and again in the library's ``__attribute__((destructor))``
    ``finalizePythonInterpreter``, which runs later and decrements a count in the freed block.
    When the block sits in a malloc free list that write corrupts the heap, and the next
    ``free`` (often libgfortran's exit handler, from numpy) aborts the host with rc 134.

    Here the library is pinned (``RTLD_NODELETE``: a host's ``dlclose`` never unmaps it, and
    the interpreter is never finalised under the feet of a later FMU) and its exported
    ``finalizePythonInterpreter`` is registered with ``on_exit``. Exit handlers run last in,
    first out, so at exit this runs before the static destructor: the pointer is released
    once, cleanly (in a host that started the interpreter for the FMU, the interpreter is
    finalised there, in pythonfmu's own thread, while every library is still loaded), and the
    two later releases find it empty. No Python code runs at exit.
    """
    if not _sys.platform.startswith("linux"):
        return
    binaries = _pathlib.Path(__file__).resolve().parent.parent / "binaries" / "linux64"
    guard = _sys.modules.setdefault("_pus6_fmu_exit_guard", type(_sys)("_pus6_fmu_exit_guard"))
    done = guard.__dict__.setdefault("libraries", set())
    mode = _os.RTLD_NOLOAD | _os.RTLD_NODELETE | _os.RTLD_NOW
    for path in sorted(binaries.glob("*.so")):
        if str(path) in done:
            continue
        try:
            library = _ctypes.CDLL(str(path), mode=mode)  # only if a host loaded it (not at build time)
            finalize = _ctypes.cast(library.finalizePythonInterpreter, _ctypes.c_void_p)
            on_exit = _ctypes.CDLL(None).on_exit
        except (OSError, AttributeError):
            continue
        on_exit.argtypes = (_ctypes.c_void_p, _ctypes.c_void_p)
        if on_exit(finalize, None) == 0:
            done.add(str(path))


_pus6_safe_exit()
if PUS6_PACKAGE not in _sys.modules:
    # First on the path even when the path already holds it further down (a process that built
    # or loaded these FMUs passes its path on to the processes it spawns, e.g. dask workers):
    # pythonfmu puts the FMU's resources folder first, which also holds the package, and a copy
    # imported from there disappears with the unzip folder when the FMU is freed.
    _root = str(_pus6_cache_root())
    if _root in _sys.path:
        _sys.path.remove(_root)
    _sys.path.insert(0, _root)
_pus6_import_or_say_why()
