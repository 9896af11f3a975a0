"""Compiled objects of the native FMUs' C files, cached by what the compiler sees.

A native build compiles the same generated C again and again (the FMI 2.0 and the FMI 3.0 builds
of one version of pus6, a rebuild in another folder): about 20-30 s per generated file and
compiler. :func:`compile_objects` compiles each C file on its own (``-c``) and keeps the object in
a cache folder under a key made of the compiler's identity (its ``--version`` text), the flags and
the file's preprocessed text (``-E -P``: the file and every header it includes, without the line
markers that name folders). The same key gives the same object, as a compiler cache such as
ccache does; any change of a source, a header, a flag or the compiler gives another key.

Cache folder: ``$PUS6_OBJECT_CACHE`` if set (``off``: no cache, every file compiled), else
``$XDG_CACHE_HOME/pus6-objects`` (default ``~/.cache/pus6-objects``), else a folder in the
temporary directory. Objects are written under a temporary name and renamed, so builds running at
the same time never read a half-written object.
"""

from __future__ import annotations

import functools
import hashlib
import os
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

from pus6._native.kernels import writable_folder

__all__ = ["OBJECT_CACHE_ENV", "CompileError", "cache_folder", "compile_objects", "run_tool"]

#: Environment variable naming the object cache folder (``off``: no cache).
OBJECT_CACHE_ENV = "PUS6_OBJECT_CACHE"


class CompileError(RuntimeError):
    """A compiler run failed; the message holds the command and the compiler's error output."""


def cache_folder() -> Path | None:
    """The folder of cached objects (created), or None when ``$PUS6_OBJECT_CACHE`` is ``off`` or no
    candidate folder can be written."""
    configured = os.environ.get(OBJECT_CACHE_ENV)
    if configured == "off":
        return None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    candidates = [Path(configured)] if configured else [Path(base) / "pus6-objects",
                                                        Path(tempfile.gettempdir()) / "pus6-objects"]
    return writable_folder(candidates)


def run_tool(command: Sequence[str]) -> str:
    """Run a build tool (compiler, linker, readelf, ...); its standard output.

    Raises
    ------
    CompileError
        If the tool is missing or exits with an error (the message holds the command and its errors).
    """
    try:
        done = subprocess.run(list(command), check=False, capture_output=True, text=True)
    except FileNotFoundError as exc:
        raise CompileError(f"{exc.filename} not found") from None
    if done.returncode != 0:
        raise CompileError(f"failed (exit {done.returncode}): {' '.join(command)}\n{done.stderr}")
    return done.stdout


@functools.cache
def _compiler_identity(compiler: str) -> str:
    """``compiler --version`` (its first lines name the compiler, its version and its build)."""
    return run_tool([compiler, "--version"])


def _key(compiler: str, flags: Sequence[str], source: Path) -> str:
    """SHA-256 of the compiler's identity, the flags and ``source`` as the compiler sees it (the
    folder it includes from is not part of the key: the text of what it includes is)."""
    preprocessed = run_tool([compiler, *flags, "-I", str(source.parent), "-E", "-P", str(source)])
    digest = hashlib.sha256()
    for part in (_compiler_identity(compiler), "\0".join(flags), source.name, preprocessed):
        digest.update(part.encode() + b"\0")
    return digest.hexdigest()


def compile_objects(compiler: str, flags: Sequence[str], sources: Path, c_files: Sequence[str],
                    work: Path) -> list[Path]:
    """Compile each of ``c_files`` (names in ``sources``) with ``compiler -c flags``; their objects.

    Parameters
    ----------
    compiler : str
        The C compiler (``gcc``, ``x86_64-w64-mingw32-gcc``).
    flags : sequence of str
        Compile flags (standard, optimisation, warnings); no ``-I``, output or ``-c`` flag.
    sources : Path
        The folder holding ``c_files`` and the headers they include (``-I sources``).
    c_files : sequence of str
        File names of the C files, in link order.
    work : Path
        A folder for the objects when there is no cache folder (:func:`cache_folder`).

    Returns
    -------
    list of Path
        One object per C file, in the order of ``c_files``: from the cache when it holds the key, else
        compiled now (and stored in the cache).

    Raises
    ------
    CompileError
        If the compiler is missing or a compile fails (the message holds the compiler's errors).
    """
    cache = cache_folder()
    objects = []
    include = ["-I", str(sources)]
    for name in c_files:
        source = sources / name
        if cache is None:
            target = work / f"{Path(name).stem}.o"
            run_tool([compiler, *flags, *include, "-c", str(source), "-o", str(target)])
            objects.append(target)
            continue
        target = cache / f"{_key(compiler, flags, source)}.o"
        if not target.is_file():
            partial = Path(tempfile.mkstemp(prefix=target.stem, suffix=".o.part", dir=cache)[1])
            try:
                run_tool([compiler, *flags, *include, "-c", str(source), "-o", str(partial)])
                os.replace(partial, target)
            finally:
                partial.unlink(missing_ok=True)
        objects.append(target)
    return objects
