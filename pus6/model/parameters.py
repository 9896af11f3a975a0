"""Mechanism parameters of the 6-PUS platform: Table 1 of the paper, masses, inertias, limits.

All values are SI and expressed in the world frame O-xyz of SPEC.md §1 (``y`` vertical,
rails along ``s = [0, 1, 0]``). The paper prints Table 1 in a frame whose ``Z`` is
vertical; :func:`table_to_world` applies the cyclic map ``(x, y, z) = (Y, Z, X)``.

The dataclass is frozen; :meth:`MechanismParameters.replace` returns a modified copy and
re-validates it. Two parameter sets are equal (``==``, and equal hashes) when every field is
equal. Parameters can be saved to and loaded from TOML files.
"""

from __future__ import annotations

import dataclasses
import functools

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from ..errors import ParameterError
from ..validation import format_values
from .rotations import matrix_from_euler_xyz

__all__ = ["MechanismParameters", "TABLE1_MM", "table_to_world", "STANDARD_GRAVITY", "FieldRule", "MECHANISM_RULES",
           "ARRAY_SHAPES", "DEMANDS", "UNIT_TOLERANCE", "SYMMETRY_TOLERANCE", "TRIANGLE_TOLERANCE", "UNBOUNDED_STROKE"]

#: Standard gravity (m/s^2). The paper prints 9.087, a digit swap of 9.807 (SPEC.md §2).
STANDARD_GRAVITY = 9.80665

#: FMU start value (m) standing for an unbounded stroke ``stroke_min = -inf`` / ``stroke_max = inf``:
#: FMI start values must be finite; the FMUs read ``|value| >= UNBOUNDED_STROKE`` as none
#: (fmu_src/common.py, and the native FMUs through the generated mechanism_rules.h).
UNBOUNDED_STROKE = 1e3

#: Table 1 of the paper in its own frame (X, Y, Z), millimetres:
#: columns xB, yB, zB, xA, yA, zA for legs 1..6.
TABLE1_MM = np.array(
    [
        [133.68, -24.99, 73.53, 61.38, -51.30, 420.0],
        [133.68, 24.99, 73.53, 61.38, 51.30, 420.0],
        [-45.19, 128.27, 73.53, 13.74, 78.81, 420.0],
        [-88.48, 103.27, 73.53, -75.12, 27.50, 420.0],
        [-88.48, -103.27, 73.53, -75.12, -27.50, 420.0],
        [-45.19, -128.27, 73.53, 13.74, -78.81, 420.0],
    ]
)


def table_to_world(points_table: np.ndarray) -> np.ndarray:
    """Map points from the paper's Table 1 frame to the world frame.

    Parameters
    ----------
    points_table : array_like, shape (..., 3)
        Points ``(X, Y, Z)`` in the table frame (any length unit).

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        The same points as ``(x, y, z) = (Y, Z, X)`` in the world frame (same unit).
    """
    p = np.asarray(points_table, dtype=float)
    return p[..., [1, 2, 0]]


#: Shapes of the array fields; every element must be finite.
ARRAY_SHAPES: dict[str, tuple[int, ...]] = {
    "rail_points": (6, 3),
    "platform_joints": (6, 3),
    "rail_axis": (3,),
    "home_pose": (6,),
    "platform_inertia": (3, 3),
    "gravity": (3,),
    "payload_inertia": (3, 3),
    "payload_com": (3,),
}


#: Largest deviation of a unit vector's norm from 1 (-).
UNIT_TOLERANCE = 1e-9
#: Largest asymmetry of an inertia matrix, relative to its largest entry (at least 1 kg m^2).
SYMMETRY_TOLERANCE = 1e-12
#: Allowance of the triangle inequality of principal moments, relative to the largest (at least 1 kg m^2).
TRIANGLE_TOLERANCE = 1e-12

#: What a :class:`FieldRule` demands of its field (see there).
DEMANDS = ("positive", "non-negative", "positive definite", "positive semi-definite", "unit vector", "below")


@dataclasses.dataclass(frozen=True)
class FieldRule:
    """One check of :class:`MechanismParameters` on one field, as data: pus6 checks the parameters by
    :data:`MECHANISM_RULES`, and the native FMUs, which carry the same parameters, by the C table
    generated from them (:mod:`pus6.codegen.headers`).

    Attributes
    ----------
    field : str
        The field checked.
    demand : str
        One of :data:`DEMANDS`: ``"positive"`` or ``"non-negative"`` (a finite number > 0 or >= 0);
        ``"positive definite"`` or ``"positive semi-definite"`` (an inertia matrix: symmetric within
        :data:`SYMMETRY_TOLERANCE`, principal moments > 0 or >= 0 that meet the triangle inequality);
        ``"unit vector"`` (norm 1 within :data:`UNIT_TOLERANCE`); ``"below"`` (less than ``other``).
    other : str
        The field that ``"below"`` compares with.
    subject : str
        What the message of ``"below"`` calls the pair.
    """

    field: str
    demand: str
    other: str = ""
    subject: str = ""

    def __post_init__(self) -> None:
        if self.demand not in DEMANDS:
            raise ValueError(f"rule of {self.field!r}: unknown demand {self.demand!r}; expected one of {DEMANDS}")

    def check(self, params: MechanismParameters) -> None:
        """Raise :class:`~pus6.errors.ParameterError` naming the field and its value unless
        ``params`` meets this rule."""
        name, value = self.field, getattr(params, self.field)
        if self.demand in ("positive", "non-negative"):
            if not (np.isfinite(value) and (value > 0 if self.demand == "positive" else value >= 0)):
                raise ParameterError(f"parameter {name!r} must be {self.demand} and finite, got {value}")
        elif self.demand.endswith("definite"):
            _check_inertia(name, value, strict=self.demand == "positive definite")
        elif self.demand == "unit vector":
            norm = float(np.linalg.norm(value))
            if abs(norm - 1.0) > UNIT_TOLERANCE:
                raise ParameterError(f"parameter {name!r} must be a unit vector, got norm {norm}")
        elif not value < getattr(params, self.other):
            raise ParameterError(
                f"{self.subject} must satisfy {name} < {self.other}, got {value}, {getattr(params, self.other)}"
            )


#: The checks of :class:`MechanismParameters` beyond the shapes and finiteness of its arrays
#: (:data:`ARRAY_SHAPES`), in their order; the reach of the home pose follows them.
MECHANISM_RULES = (
    *(FieldRule(name, "positive") for name in ("link_length", "platform_mass", "slider_mass", "link_mass",
                                               "link_inertia_transverse")),
    *(FieldRule(name, "non-negative") for name in ("link_inertia_axial", "payload_mass")),
    FieldRule("platform_inertia", "positive definite"),
    FieldRule("payload_inertia", "positive semi-definite"),
    FieldRule("rail_axis", "unit vector"),
    FieldRule("stroke_min", "below", other="stroke_max", subject="stroke limits"),
)


@dataclasses.dataclass(frozen=True, eq=False)
class MechanismParameters:
    """Geometry and mass properties of the 6-PUS mechanism (SI units, world frame).

    Parameters
    ----------
    rail_points : numpy.ndarray, shape (6, 3)
        Rail base point ``B_i`` of each leg (m); the slider coordinate ``d_i`` is 0 there.
    platform_joints : numpy.ndarray, shape (6, 3)
        Spherical-joint centre ``a_i^p`` of each leg in the platform frame, relative to the
        platform centre P (m).
    rail_axis : numpy.ndarray, shape (3,)
        Unit direction ``s`` of the rails (prismatic joints), world frame.
    link_length : float
        Distance ``l`` between the U-joint and S-joint centres of a link (m).
    platform_mass : float
        Mass ``m_p`` of the moving platform (kg); its centre of mass is P.
    platform_inertia : numpy.ndarray, shape (3, 3)
        Inertia ``I_p`` of the platform about P in the platform frame (kg m^2).
    slider_mass : float
        Mass ``m_b`` of one slider (carriage), which translates along ``s`` only (kg).
    link_mass : float
        Mass ``m_l`` of one link, centre of mass at mid-link (kg).
    link_inertia_transverse : float
        Link inertia about its centre of mass, about an axis perpendicular to the link (kg m^2).
    link_inertia_axial : float
        Link inertia about its own axis (kg m^2). The link's spin is not modelled (SPEC.md §3),
        so this value never changes the dynamics; it is kept for completeness and for CAD checks.
    gravity : numpy.ndarray, shape (3,)
        Gravitational acceleration vector (m/s^2), world frame.
    home_pose : numpy.ndarray, shape (6,)
        Home pose ``[px, py, pz, alpha, beta, gamma]`` (m, rad).
    payload_mass : float
        Mass of a payload rigidly fixed to the platform, e.g. the child's pelvis (kg). 0 = none.
    payload_inertia : numpy.ndarray, shape (3, 3)
        Payload inertia about its own centre of mass, platform frame (kg m^2).
    payload_com : numpy.ndarray, shape (3,)
        Payload centre of mass relative to P, platform frame (m).
    stroke_min, stroke_max : float
        Slider stroke limits (m) for ``d_i``; the defaults are unbounded, since the paper's
        closed-loop trajectory climbs 2.5 m along the rails (SPEC.md §6).
    """

    rail_points: np.ndarray
    platform_joints: np.ndarray
    rail_axis: np.ndarray
    link_length: float
    platform_mass: float
    platform_inertia: np.ndarray
    slider_mass: float
    link_mass: float
    link_inertia_transverse: float
    link_inertia_axial: float
    gravity: np.ndarray
    home_pose: np.ndarray
    payload_mass: float = 0.0
    payload_inertia: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((3, 3)))
    payload_com: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    stroke_min: float = -np.inf
    stroke_max: float = np.inf

    def __post_init__(self) -> None:
        for name, shape in ARRAY_SHAPES.items():
            value = _real_array(name, getattr(self, name))
            if value.shape != shape:
                raise ParameterError(f"parameter {name!r} must have shape {shape}, got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ParameterError(f"parameter {name!r} contains NaN or inf: {value.tolist()}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        for name in _scalar_names():
            raw = getattr(self, name)
            if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, (int, float, np.integer, np.floating)):
                raise ParameterError(f"parameter {name!r} must be a real number, got {type(raw).__name__} {raw!r}")
            object.__setattr__(self, name, float(raw))
        self._validate()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MechanismParameters):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    def __hash__(self) -> int:
        return hash(tuple(np.asarray(getattr(self, f.name)).tobytes() for f in dataclasses.fields(self)))

    # ------------------------------------------------------------------ validation
    def _validate(self) -> None:
        for rule in MECHANISM_RULES:
            rule.check(self)
        self._check_home_reachable()

    def _check_home_reachable(self) -> None:
        # Closed-form reach test at the home pose (SPEC.md §3).
        pose = self.home_pose
        r = pose[:3] + self.platform_joints @ matrix_from_euler_xyz(pose[3:]).T - self.rail_points
        along = r @ self.rail_axis
        across2 = np.sum(r * r, axis=1) - along**2
        radicand = self.link_length**2 - across2
        bad = np.flatnonzero(radicand < 0)
        if bad.size:
            raise ParameterError(
                f"leg(s) {', '.join(str(i + 1) for i in bad)} cannot reach the home pose {format_values(pose)}: "
                f"the joint is {np.sqrt(across2[bad]).round(6).tolist()} m from the rail axis, "
                f"more than the link length {self.link_length} m"
            )

    # ------------------------------------------------------------------ constructors
    @classmethod
    @functools.cache
    def paper(cls) -> MechanismParameters:
        """Parameters of Niu et al. (2025), Table 1 and Section 5.1, mapped per SPEC.md §1–2
        (built once: the parameters are frozen, their arrays read-only)."""
        B = table_to_world(TABLE1_MM[:, 0:3]) / 1000.0
        A = table_to_world(TABLE1_MM[:, 3:6]) / 1000.0
        home = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
        return cls(
            rail_points=B,
            platform_joints=A - home[:3],
            rail_axis=np.array([0.0, 1.0, 0.0]),
            link_length=0.2582,
            platform_mass=1.734,
            platform_inertia=np.diag([3.486e-3, 6.620e-3, 3.486e-3]),
            slider_mass=0.719,
            link_mass=0.171,
            link_inertia_transverse=0.8e-3,
            link_inertia_axial=0.2e-3,
            gravity=np.array([0.0, -STANDARD_GRAVITY, 0.0]),
            home_pose=home,
        )

    def replace(self, **changes: Any) -> MechanismParameters:
        """Return a validated copy with some fields changed, e.g. ``p.replace(payload_mass=8.0)``."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ParameterError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)

    @property
    def total_mass(self) -> float:
        """Mass of everything the actuators carry (kg): platform, payload, 6 sliders, 6 links."""
        return self.platform_mass + self.payload_mass + 6.0 * (self.slider_mass + self.link_mass)

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, Any]:
        """Plain-Python representation (lists and floats); infinite stroke limits are omitted."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                out[f.name] = value.tolist()
            elif np.isfinite(value):
                out[f.name] = float(value)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> MechanismParameters:
        """Build parameters from a mapping; missing keys take the paper's values.

        Parameters
        ----------
        data : dict
            Field names to values (SI units, world frame).
        source : str
            Name of the origin (a file name) used in error messages.
        """
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = set(data) - set(names)
        if unknown:
            raise ParameterError(
                f"{source}: unknown parameter key(s): {', '.join(sorted(unknown))}; expected any of: {', '.join(names)}"
            )
        try:
            return cls.paper().replace(**data)
        except ParameterError as exc:
            raise ParameterError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> MechanismParameters:
        """Load parameters from a TOML file (keys as in :meth:`to_dict`, any subset)."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ParameterError(f"parameter file not found: {path}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path}: not valid TOML: {exc}") from None
        if "mechanism" in data:
            outside = sorted(set(data) - {"mechanism"})
            if outside:
                raise ParameterError(
                    f"{path}: key(s) {', '.join(outside)} outside the [mechanism] table; "
                    "put every parameter inside [mechanism] (or use no table at all)"
                )
            data = data["mechanism"]
        return cls.from_dict(data, source=str(path))

    def to_toml(self, path: str | Path) -> None:
        """Write the parameters to a TOML file that :meth:`from_toml` reads back exactly."""
        Path(path).write_text(tomli_w.dumps({"mechanism": self.to_dict()}))


def _real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a new float array; booleans, complex numbers and text are refused."""
    raw = np.asarray(value)
    if raw.dtype.kind not in "iuf":
        raise ParameterError(f"parameter {name!r} must hold real numbers, got {raw.dtype} values: {value!r}")
    return np.array(raw, dtype=float)


def _scalar_names() -> list[str]:
    return [f.name for f in dataclasses.fields(MechanismParameters) if f.name not in ARRAY_SHAPES]


def _check_inertia(name: str, inertia: np.ndarray, strict: bool) -> None:
    if not np.allclose(inertia, inertia.T, rtol=0, atol=SYMMETRY_TOLERANCE * max(1.0, np.abs(inertia).max())):
        raise ParameterError(f"parameter {name!r} must be symmetric, got {inertia.tolist()}")
    eig = np.linalg.eigvalsh(inertia)
    if (strict and eig.min() <= 0) or (not strict and eig.min() < -1e-15):
        kind = "positive definite" if strict else "positive semi-definite"
        raise ParameterError(f"parameter {name!r} must be {kind}, eigenvalues {eig.tolist()}")
    # Triangle inequality of principal moments (a physical rigid body).
    if eig.max() > eig.sum() - eig.max() + TRIANGLE_TOLERANCE * max(1.0, eig.max()):
        raise ParameterError(
            f"parameter {name!r} violates the triangle inequality of principal moments: {eig.tolist()}"
        )
