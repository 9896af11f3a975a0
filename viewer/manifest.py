"""Mesh manifests: which mesh file draws which body, in which unit, placed how.

A manifest is a TOML file with one ``[[body]]`` table per body of :data:`viewer.bodies.BODIES`
(every body exactly once)::

    [[body]]
    body = "platform"             # the body this mesh draws
    file = "platform.stl"         # relative to the manifest (or absolute); any format trimesh reads
    unit = "m"                    # length unit of the file and of `translation`: m, cm, mm or in
    color = [200, 200, 205]       # RGB 0-255 (the viewer colours the platform by error)
    translation = [0.0, 0.0, 0.0] # mesh-frame origin in the body frame, in `unit`
    rotation_xyz_deg = [0.0, 0.0, 0.0]   # mesh frame to body frame, R = Rx Ry Rz (degrees)

A vertex ``v`` of the file lands at ``R k v + k t`` in the body frame (m), with ``k`` the unit's
length in metres (``mm``: 0.001), ``t`` the translation and ``R`` the rotation.
:func:`read_manifest` checks the file; :func:`load_meshes` reads the meshes (with trimesh) into
body-frame vertices in metres. Every problem raises :class:`~viewer.errors.MeshError` naming
the manifest, the body and the file.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import numpy as np
import tomli_w

from pus6.model.rotations import matrix_from_euler_xyz

from .bodies import BODIES
from .errors import MeshError

__all__ = [
    "UNITS",
    "MeshEntry",
    "BodyMesh",
    "read_manifest",
    "write_manifest",
    "load_meshes",
    "MANIFEST_NAME",
    "DEFAULT_MANIFEST",
]

#: File name of a manifest inside a mesh folder.
MANIFEST_NAME = "manifest.toml"


def _default_manifest() -> Path:
    """``viewer/meshes/manifest.toml`` of an installed pus6 (the wheel carries the repository's
    ``meshes/`` there), else ``meshes/manifest.toml`` of the repository this viewer runs from."""
    here = Path(__file__).resolve().parent
    installed = here / "meshes" / MANIFEST_NAME
    return installed if installed.is_file() else here.parent / "meshes" / MANIFEST_NAME


#: The manifest the viewer uses unless told otherwise (:func:`_default_manifest`).
DEFAULT_MANIFEST = _default_manifest()
#: Length of each unit (m).
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
_KEYS = {"body", "file", "unit", "color", "translation", "rotation_xyz_deg"}


@dataclasses.dataclass(frozen=True)
class MeshEntry:
    """One ``[[body]]`` table of a manifest.

    Attributes
    ----------
    body : str
        Body name (:data:`viewer.bodies.BODIES`).
    file : pathlib.Path
        Mesh file, absolute.
    unit : str
        Length unit of the file and of :attr:`translation` (a key of :data:`UNITS`).
    color : tuple of int
        RGB, 0–255.
    translation : tuple of float
        Mesh-frame origin in the body frame (``unit``).
    rotation_xyz_deg : tuple of float
        Mesh-to-body rotation ``R = Rx Ry Rz`` (degrees).
    """

    body: str
    file: Path
    unit: str = "m"
    color: tuple[int, int, int] = (180, 180, 185)
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation_xyz_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_toml(self, folder: Path) -> str:
        """The entry as a ``[[body]]`` table, its file relative to ``folder`` when inside it."""
        file = self.file.resolve()
        file = file.relative_to(folder) if file.is_relative_to(folder) else file
        numbers = {"translation": self.translation, "rotation_xyz_deg": self.rotation_xyz_deg}
        lines = ["[[body]]", tomli_w.dumps({"body": self.body, "file": file.as_posix(), "unit": self.unit}).rstrip()]
        lines.append(f"color = [{', '.join(str(int(c)) for c in self.color)}]")
        lines += [f"{key} = [{', '.join(repr(round(float(v), 9)) for v in value)}]" for key, value in numbers.items()]
        return "\n".join(lines) + "\n"


@dataclasses.dataclass(frozen=True, eq=False)
class BodyMesh:
    """A body's mesh ready to draw: vertices in the body frame (m), triangles, colour."""

    body: str
    vertices: np.ndarray
    faces: np.ndarray
    color: tuple[int, int, int]


def read_manifest(path: str | Path) -> list[MeshEntry]:
    """Read and check a manifest (mesh files are not opened yet).

    Parameters
    ----------
    path : str or pathlib.Path
        The manifest, or a folder holding ``manifest.toml``.

    Returns
    -------
    list of MeshEntry
        In the order of :data:`viewer.bodies.BODIES`.

    Raises
    ------
    MeshError
        If the manifest is missing or malformed, or does not name every body exactly once.
    """
    path = Path(path)
    if path.is_dir():
        path = path / MANIFEST_NAME
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise MeshError(f"mesh manifest not found: {path}") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise MeshError(f"mesh manifest {path} cannot be read: {exc}") from None
    tables = data.get("body")
    if not isinstance(tables, list) or set(data) - {"body"}:
        raise MeshError(f"mesh manifest {path}: expected only [[body]] tables, got keys {sorted(data)}")
    entries = [_entry(path, k, table) for k, table in enumerate(tables)]
    names = [entry.body for entry in entries]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    missing = [name for name in BODIES if name not in names]
    if duplicates or missing:
        problems = [f"duplicate {', '.join(duplicates)}"] if duplicates else []
        problems += [f"missing {', '.join(missing)}"] if missing else []
        raise MeshError(f"mesh manifest {path}: every body needs exactly one [[body]] entry: {'; '.join(problems)}")
    return sorted(entries, key=lambda entry: BODIES.index(entry.body))


def _entry(path: Path, k: int, table: Any) -> MeshEntry:
    """Check the ``k``-th ``[[body]]`` table of manifest ``path``."""
    where = f"mesh manifest {path}, [[body]] entry {k + 1}"
    if not isinstance(table, dict):
        raise MeshError(f"{where}: not a table")
    if "body" in table:
        where += f" ({table['body']!r})"
    unknown = sorted(set(table) - _KEYS)
    if unknown or not {"body", "file"} <= set(table):
        raise MeshError(
            f"{where}: needs 'body' and 'file', may have {sorted(_KEYS - {'body', 'file'})}; got {sorted(table)}"
        )
    if table["body"] not in BODIES:
        raise MeshError(f"{where}: unknown body; expected one of {', '.join(BODIES)}")
    unit = table.get("unit", "m")
    if unit not in UNITS:
        raise MeshError(f"{where}: unknown unit {unit!r}; expected one of {', '.join(UNITS)}")
    return MeshEntry(
        body=table["body"],
        file=path.parent / str(table["file"]),
        unit=unit,
        color=tuple(int(c) for c in _numbers(where, "color", table.get("color", MeshEntry.color), 0, 255)),
        translation=_numbers(where, "translation", table.get("translation", MeshEntry.translation)),
        rotation_xyz_deg=_numbers(where, "rotation_xyz_deg", table.get("rotation_xyz_deg", MeshEntry.rotation_xyz_deg)),
    )


def _numbers(where: str, key: str, value: Any, low: float = -np.inf, high: float = np.inf) -> tuple[float, ...]:
    """Three finite numbers in [low, high]."""
    try:
        numbers = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        numbers = ()
    if len(numbers) != 3 or not all(np.isfinite(v) and low <= v <= high for v in numbers):
        bounds = f" in [{low:g}, {high:g}]" if np.isfinite(low) else ""
        raise MeshError(f"{where}: {key!r} must be 3 finite numbers{bounds}, got {value!r}")
    return numbers


def write_manifest(path: str | Path, entries: Sequence[MeshEntry], header: str = "") -> Path:
    """Write a manifest (files relative to its folder when inside it); returns its path.

    Parameters
    ----------
    path : str or pathlib.Path
        The manifest file.
    entries : sequence of MeshEntry
        One per body.
    header : str
        Comment lines written first (each prefixed with ``#``).
    """
    path = Path(path)
    comments = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    tables = [entry.to_toml(path.parent.resolve()) for entry in entries]
    path.write_text(comments + "\n" + "\n".join(tables))
    return path


def load_meshes(entries: Sequence[MeshEntry]) -> dict[str, BodyMesh]:
    """Read every entry's mesh file and place it in its body frame (m).

    A file shared by several entries is read once.

    Raises
    ------
    MeshError
        If a file is missing, unreadable, or holds no triangles (the message names the
        manifest entry's body and the file).
    """
    import trimesh  # heavy (about 0.8 s): imported only when meshes are read

    cache: dict[Path, tuple[np.ndarray, np.ndarray]] = {}
    meshes = {}
    for entry in entries:
        if entry.file not in cache:
            cache[entry.file] = _read_mesh(trimesh, entry)
        vertices, faces = cache[entry.file]
        scale = UNITS[entry.unit]
        rotation = matrix_from_euler_xyz(np.radians(entry.rotation_xyz_deg))
        placed = scale * vertices @ rotation.T + scale * np.asarray(entry.translation)
        meshes[entry.body] = BodyMesh(entry.body, placed.astype(np.float32), faces, entry.color)
    return meshes


def _read_mesh(trimesh: Any, entry: MeshEntry) -> tuple[np.ndarray, np.ndarray]:
    where = f"mesh file {entry.file} (manifest entry for body {entry.body!r})"
    if not entry.file.is_file():
        raise MeshError(f"{where} not found")
    try:
        mesh = trimesh.load(entry.file, force="mesh")
    except Exception as exc:  # trimesh raises many kinds for a bad file
        raise MeshError(f"{where} cannot be read as a mesh: {type(exc).__name__}: {exc}") from None
    faces = np.asarray(getattr(mesh, "faces", ()), dtype=np.uint32)
    if faces.ndim != 2 or faces.shape[0] == 0:
        raise MeshError(f"{where} holds no triangles")
    return np.asarray(mesh.vertices, dtype=float), faces
