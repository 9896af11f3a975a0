"""The compiled kernels' cache (pus6._jit): one directory per version of pus6's sources, so that a
kernel edited in one file can never leave a caller in another file running its old machine code."""

from __future__ import annotations

import shutil
from pathlib import Path

import numba

import pus6
from pus6 import _jit

PACKAGE = Path(pus6.__file__).resolve().parent


def _twice(x):
    return 2.0 * x


def test_the_digest_changes_with_any_source_file_and_only_with_them(tmp_path):
    copy = tmp_path / "pus6"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert _jit.digest_of(copy) == _jit.source_digest()  # the same sources, the same version
    (copy / "notes.txt").write_text("not a source")
    assert _jit.digest_of(copy) == _jit.source_digest()
    kernel = copy / "hardware" / "actuation_kernels.py"  # a callee of the compiled loop, in another file
    kernel.write_text(kernel.read_text() + "\n# edited\n")
    edited = _jit.digest_of(copy)
    assert edited != _jit.source_digest()
    (copy / "model" / "extra.py").write_text("")
    assert _jit.digest_of(copy) not in (edited, _jit.source_digest())


def test_kernels_cache_in_the_versions_directory_and_leave_numbas_setting_alone(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    target = Path(_jit.cache_dir())
    assert target == tmp_path / f"pus6-{_jit.source_digest()}"
    before = numba.config.CACHE_DIR
    twice = _jit.njit(_twice)
    assert numba.config.CACHE_DIR == before  # other numba code in the process keeps its own cache
    assert twice(1.5) == 3.0
    assert list(target.rglob("*.nbi")), "the kernel's cache index is in the version's directory"


def test_the_default_directory_is_the_users_cache(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert Path(_jit.cache_dir()) == tmp_path / "pus6-numba" / f"pus6-{_jit.source_digest()}"
