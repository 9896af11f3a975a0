"""The object cache of the native builds (fmu_src/native/objects.py): same input, same object; any
change of a source, an included header, a flag, another folder with the same files."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from fmu_src.native import objects
from fmu_src.native.objects import CompileError, compile_objects

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc (Debian package gcc)")

FLAGS = ["-std=c99", "-O1", "-fPIC", "-Wall"]


def _sources(folder, value: str = "2.0"):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scale.h").write_text(f"#define SCALE {value}\n")
    (folder / "a.c").write_text('#include "scale.h"\ndouble twice(double x) { return SCALE * x; }\n')
    (folder / "b.c").write_text("double square(double x) { return x * x; }\n")
    return folder


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv(objects.OBJECT_CACHE_ENV, str(folder))
    return folder


def _compiles(monkeypatch) -> list[list[str]]:
    """Record the compiler runs that compile (``-c``)."""
    seen: list[list[str]] = []
    real = objects.run_tool

    def counting(command):
        if "-c" in command:
            seen.append(list(command))
        return real(command)

    monkeypatch.setattr(objects, "run_tool", counting)
    return seen


def test_the_same_files_in_another_folder_reuse_the_objects(tmp_path, cache, monkeypatch):
    compiles = _compiles(monkeypatch)
    first = compile_objects("gcc", FLAGS, _sources(tmp_path / "one"), ["a.c", "b.c"], tmp_path)
    assert len(compiles) == 2 and all(p.parent == cache and p.is_file() for p in first)
    again = compile_objects("gcc", FLAGS, _sources(tmp_path / "two"), ["a.c", "b.c"], tmp_path)
    assert again == first and len(compiles) == 2  # nothing compiled the second time
    assert sorted(p.name for p in cache.iterdir()) == sorted(p.name for p in first)  # no partial file left


def test_a_changed_header_or_flag_compiles_again(tmp_path, cache, monkeypatch):
    compiles = _compiles(monkeypatch)
    (a, b) = compile_objects("gcc", FLAGS, _sources(tmp_path / "one"), ["a.c", "b.c"], tmp_path)
    (a3, b3) = compile_objects("gcc", FLAGS, _sources(tmp_path / "three", "3.0"), ["a.c", "b.c"], tmp_path)
    assert a3 != a and b3 == b and len(compiles) == 3  # only the file that includes the header
    assert a3.read_bytes() != a.read_bytes()
    (a2,) = compile_objects("gcc", [*FLAGS[:1], "-O2", *FLAGS[2:]], _sources(tmp_path / "one"), ["a.c"], tmp_path)
    assert a2 not in (a, a3) and len(compiles) == 4


def test_off_compiles_into_the_work_folder(tmp_path, monkeypatch):
    monkeypatch.setenv(objects.OBJECT_CACHE_ENV, "off")
    compiles = _compiles(monkeypatch)
    work = tmp_path / "work"
    work.mkdir()
    made = compile_objects("gcc", FLAGS, _sources(tmp_path / "one"), ["a.c", "b.c"], work)
    assert made == [work / "a.o", work / "b.o"] and len(compiles) == 2


def test_linked_objects_equal_the_one_command_build(tmp_path, cache):
    """The shared library linked from the (cached) objects is byte for byte the one that a single
    ``gcc -shared`` of the C files gives."""
    sources = _sources(tmp_path / "one")
    made = compile_objects("gcc", FLAGS, sources, ["a.c", "b.c"], tmp_path)
    subprocess.run(["gcc", "-shared", "-o", str(tmp_path / "linked.so"), *map(str, made), "-lm"], check=True)
    subprocess.run(["gcc", *FLAGS, "-shared", "-I", str(sources), "-o", str(tmp_path / "direct.so"),
                    str(sources / "a.c"), str(sources / "b.c"), "-lm"], check=True)
    assert (tmp_path / "linked.so").read_bytes() == (tmp_path / "direct.so").read_bytes()


def test_a_compile_error_names_the_command_and_the_compilers_message(tmp_path, cache):
    sources = _sources(tmp_path / "one")
    (sources / "bad.c").write_text("double broken(double x) { return x * ; }\n")
    with pytest.raises(CompileError, match=r"(?s)failed \(exit 1\): gcc .*bad\.c.*expected expression"):
        compile_objects("gcc", FLAGS, sources, ["bad.c"], tmp_path)
    assert not list(cache.glob("*.part"))
