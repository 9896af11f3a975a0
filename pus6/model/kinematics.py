"""Kinematics of the 6-PUS mechanism (SPEC.md §3, Eqs. 3–23): compiled kernels.

Each leg's formulas live in one per-leg function (``leg_*``) working on 3-vector tuples
(:mod:`pus6.model.vec3`); the array functions loop over the six legs in compiled code, and the
batch functions over many poses. Mechanism parameters arrive packed in one flat array
(:func:`pack_parameters`), which keeps the call overhead of the compiled kernels small. Users normally call these through
:class:`pus6.Mechanism`, which validates inputs and raises clear errors; the kernels
themselves never raise and mark an unreachable leg with NaN.

Notation (world frame): ``P`` platform centre, ``R`` platform rotation, ``a_i = R a_i^p``
joint vector, ``B_i`` rail point, ``s`` rail axis, ``d_i`` slider position, ``e_i`` unit link
direction (slider to platform), ``l`` link length. A *twist* is ``[v_p; omega]``, the velocity
of P and the world-frame angular velocity of the platform.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit, njit_parallel, prange
from . import vec3
from .parameters import MechanismParameters
from .rotations import (
    euler_rate_matrix_derivative_into,
    euler_rate_matrix_into,
    euler_rates_from_angular_into,
    matrix_from_euler_xyz,
    matrix_from_euler_xyz_into,
)
from .small_linalg import block_view, matmul_into, matvec, matvec_into, solve_in_place

__all__ = [
    "POSE_AXES",
    "pack_parameters",
    "leg_pose",
    "leg_rates",
    "leg_accelerations",
    "leg_jacobian_row",
    "leg_geometry",
    "slider_positions",
    "slider_positions_into",
    "twist_jacobian",
    "twist_jacobian_into",
    "twist_map",
    "twist_map_into",
    "twist_map_bias",
    "twist_map_bias_into",
    "twist_map_solve_into",
    "jacobian",
    "jacobian_into",
    "slider_accelerations",
    "configuration_measures",
    "configuration_measures_into",
    "state_status",
    "state_status_batch",
    "slider_positions_batch",
    "jacobian_batch",
    "forward_kinematics_newton",
]

# Layout of the packed parameter vector: name -> (start, shape).
_LAYOUT: dict[str, tuple[int, tuple[int, ...]]] = {}
_offset = 0
for _name, _shape in (
    ("rail_points", (6, 3)),
    ("platform_joints", (6, 3)),
    ("rail_axis", (3,)),
    ("gravity", (3,)),
    ("platform_inertia", (3, 3)),
    ("payload_inertia", (3, 3)),
    ("payload_com", (3,)),
    ("link_length", ()),
    ("platform_mass", ()),
    ("slider_mass", ()),
    ("link_mass", ()),
    ("link_inertia_transverse", ()),
    ("link_inertia_axial", ()),
    ("payload_mass", ()),
):
    _LAYOUT[_name] = (_offset, _shape)
    _offset += int(np.prod(_shape)) if _shape else 1
PACKED_SIZE = _offset


def pack_parameters(params: MechanismParameters) -> np.ndarray:
    """Flatten the parameters the kernels need into one float array.

    Parameters
    ----------
    params : MechanismParameters

    Returns
    -------
    numpy.ndarray, shape (PACKED_SIZE,)
        Read-only; the layout is private to this module and :mod:`pus6.model.dynamics`.
    """
    packed = np.empty(PACKED_SIZE)
    for name, (start, shape) in _LAYOUT.items():
        size = int(np.prod(shape)) if shape else 1
        packed[start : start + size] = np.ravel(getattr(params, name))
    packed.setflags(write=False)
    return packed


# Offsets as module constants so that numba treats them as compile-time literals.
_B = _LAYOUT["rail_points"][0]
_AP = _LAYOUT["platform_joints"][0]
_S = _LAYOUT["rail_axis"][0]
_L = _LAYOUT["link_length"][0]

#: Names of the pose coordinates ``x = [px, py, pz, alpha, beta, gamma]`` in messages and verdicts: the
#: position x, y, z of P (m), then the Euler angles (rad).
POSE_AXES = ("x", "y", "z", "alpha", "beta", "gamma")

#: Status codes of :func:`state_status`.
STATUS_OK = 0
STATUS_NOT_FINITE = 1
STATUS_UNREACHABLE = 2
STATUS_LEG_SINGULAR = 3
STATUS_EULER_SINGULAR = 4


@njit
def packed_row(packed, start, i):
    """Row ``i`` of an (n, 3) block of the packed parameters as a 3-tuple."""
    k = start + 3 * i
    return (packed[k], packed[k + 1], packed[k + 2])


@njit
def rail_axis(packed):
    """The rail direction ``s`` as a 3-tuple."""
    return (packed[_S], packed[_S + 1], packed[_S + 2])


# ---------------------------------------------------------------------- one leg
@njit
def leg_pose(R, position, packed, i):
    """Closed-form inverse kinematics of leg ``i`` (Eq. 3, SPEC.md §3).

    Parameters
    ----------
    R : numpy.ndarray, shape (3, 3)
        Platform rotation.
    position : tuple of 3 float
        Platform centre P (m).
    packed : numpy.ndarray
        Output of :func:`pack_parameters`.
    i : int
        Leg index, 0..5.

    Returns
    -------
    a : tuple
        Joint vector ``a_i = R a_i^p`` (m).
    d : float
        Slider position ``d_i = r.s - sqrt(l^2 - |r - (r.s) s|^2)`` (m), ``r = P + a_i - B_i``;
        NaN if the leg cannot reach.
    e : tuple
        Unit link direction ``(r - d s) / l`` (slider to platform).
    radicand : float
        ``l^2 - |r_perp|^2`` (m^2); negative means unreachable.
    """
    s = rail_axis(packed)
    length = packed[_L]
    a = vec3.matvec(R, packed_row(packed, _AP, i))
    r = vec3.sub(vec3.add(position, a), packed_row(packed, _B, i))
    along = vec3.dot(r, s)
    radicand = length * length - (vec3.dot(r, r) - along * along)
    d = along - np.sqrt(radicand)
    e = vec3.scale(1.0 / length, vec3.axpy(-d, s, r))
    return a, d, e, radicand


@njit
def leg_rates(a, e, packed, v, w):
    """Velocities of leg ``i`` for a platform twist ``(v, w)`` (Eqs. 4, 6).

    Returns
    -------
    v_a : tuple
        S-joint velocity ``v + w x a_i`` (m/s), Eq. 4.
    d_dot : float
        Slider rate ``e_i . v_a / (e_i . s)`` (m/s), Eq. 6.
    u : tuple
        ``v_a - d_dot s`` (m/s): the S joint's velocity relative to the U joint, normal to
        ``e_i``. The link's angular velocity is ``e_i x u / l`` (Eq. 7, no spin) and its
        centre-of-mass velocity ``(d_dot s + v_a) / 2`` (Eq. 8).
    """
    s = rail_axis(packed)
    v_a = vec3.add(v, vec3.cross(w, a))
    d_dot = vec3.dot(e, v_a) / vec3.dot(e, s)
    return v_a, d_dot, vec3.axpy(-d_dot, s, v_a)


@njit
def leg_accelerations(a, e, packed, u, w, dv, dw):
    """Accelerations of leg ``i`` for a twist rate ``(dv, dw)`` (Eqs. 11, 13).

    Returns
    -------
    acc_a : tuple
        S-joint acceleration ``dv + dw x a + w x (w x a)`` (m/s^2), Eq. 11.
    d_ddot : float
        Slider acceleration ``(e . acc_a + l |omega_l|^2) / (e . s)`` (m/s^2), Eq. 13, with
        ``l |omega_l|^2 = |u|^2 / l``.
    """
    s = rail_axis(packed)
    acc_a = vec3.add(vec3.add(dv, vec3.cross(dw, a)), vec3.cross(w, vec3.cross(w, a)))
    d_ddot = (vec3.dot(e, acc_a) + vec3.dot(u, u) / packed[_L]) / vec3.dot(e, s)
    return acc_a, d_ddot


@njit
def leg_jacobian_row(a, e, packed):
    """Row ``i`` of ``J_inv`` (Eq. 18): ``[e_i, a_i x e_i] / (e_i . s)`` as two 3-tuples."""
    k = 1.0 / vec3.dot(e, rail_axis(packed))
    return vec3.scale(k, e), vec3.scale(k, vec3.cross(a, e))


# ---------------------------------------------------------------------- six legs
@njit
def leg_geometry(x: np.ndarray, packed: np.ndarray):
    """Inverse kinematics of all six legs (:func:`leg_pose` per leg).

    Parameters
    ----------
    x : numpy.ndarray, shape (6,)
        Pose ``[px, py, pz, alpha, beta, gamma]`` (m, rad).
    packed : numpy.ndarray
        Output of :func:`pack_parameters`.

    Returns
    -------
    R : numpy.ndarray, shape (3, 3)
        Platform rotation.
    a : numpy.ndarray, shape (6, 3)
        Joint vectors (m).
    d : numpy.ndarray, shape (6,)
        Slider positions (m); NaN for a leg that cannot reach the pose.
    e : numpy.ndarray, shape (6, 3)
        Unit link directions.
    radicand : numpy.ndarray, shape (6,)
        ``l^2 - |r_perp|^2`` (m^2).
    """
    R = matrix_from_euler_xyz(x[3:6])
    position = (x[0], x[1], x[2])
    a = np.empty((6, 3))
    e = np.empty((6, 3))
    d = np.empty(6)
    radicand = np.empty(6)
    for i in range(6):
        a_i, d_i, e_i, radicand_i = leg_pose(R, position, packed, i)
        d[i] = d_i
        radicand[i] = radicand_i
        for k in range(3):
            a[i, k] = a_i[k]
            e[i, k] = e_i[k]
    return R, a, d, e, radicand


@njit
def slider_positions(x: np.ndarray, packed: np.ndarray) -> np.ndarray:
    """Slider positions ``d`` (m) of one pose; NaN marks an unreachable leg."""
    d = np.empty(6)
    slider_positions_into(x, packed, d, np.empty((3, 3)))
    return d


@njit
def slider_positions_into(x, packed, d, R) -> None:
    """:func:`slider_positions` written into ``d`` (6,), the rotation into ``R`` (3, 3) (no allocation)."""
    matrix_from_euler_xyz_into(x[3:6], R)
    position = (x[0], x[1], x[2])
    for i in range(6):
        d[i] = leg_pose(R, position, packed, i)[1]


@njit
def twist_jacobian(x: np.ndarray, packed: np.ndarray) -> np.ndarray:
    """``J_inv`` (6, 6) of Eq. 18: ``d_dot = J_inv @ [v_p; omega]``."""
    J_inv = np.empty((6, 6))
    twist_jacobian_into(x, packed, J_inv, np.empty((3, 3)))
    return J_inv


@njit
def twist_jacobian_into(x, packed, J_inv, R) -> None:
    """:func:`twist_jacobian` written into ``J_inv`` (6, 6), the rotation into ``R`` (3, 3) (no allocation)."""
    matrix_from_euler_xyz_into(x[3:6], R)
    position = (x[0], x[1], x[2])
    for i in range(6):
        a, _, e, _ = leg_pose(R, position, packed, i)
        linear, angular = leg_jacobian_row(a, e, packed)
        for k in range(3):
            J_inv[i, k] = linear[k]
            J_inv[i, 3 + k] = angular[k]


@njit
def twist_map(x: np.ndarray, exact: bool) -> np.ndarray:
    """Matrix ``T(x)`` with ``[v_p; omega] = T(x) x_dot``: ``blockdiag(I, E)`` or, for the
    paper's approximation (``exact=False``), the identity."""
    T = np.empty((6, 6))
    twist_map_into(x, exact, T)
    return T


@njit
def twist_map_into(x: np.ndarray, exact: bool, T: np.ndarray) -> None:
    """:func:`twist_map` written into ``T`` (6, 6), every entry (no allocation)."""
    for r in range(6):
        for c in range(6):
            T[r, c] = 0.0
        T[r, r] = 1.0
    if exact:
        euler_rate_matrix_into(x[3:6], T[3:6, 3:6])


@njit
def twist_map_solve_into(x: np.ndarray, twist: np.ndarray, exact: bool, out: np.ndarray) -> None:
    """Solve ``T(x) out = twist`` (:func:`twist_map`) in closed form, into ``out`` (6,).

    The translational part is the same; the rotational one is :func:`pus6.model.rotations.euler_rates_from_angular_into`
    for the exact map and the same for the paper's. Works on rates and on accelerations
    alike; ``out`` may be ``twist``. Not finite at the Euler singularity ``cos(beta) = 0``.
    """
    for k in range(6):
        out[k] = twist[k]
    if exact:
        euler_rates_from_angular_into(x[3:6], twist[3:6], out[3:6])


@njit
def twist_map_bias(x: np.ndarray, x_dot: np.ndarray, exact: bool) -> np.ndarray:
    """Velocity-product part of the twist rate, ``dT/dt @ x_dot`` (zero for the paper map)."""
    out = np.empty(6)
    twist_map_bias_into(x, x_dot, exact, out, np.empty((3, 3)))
    return out


@njit
def twist_map_bias_into(x: np.ndarray, x_dot: np.ndarray, exact: bool, out: np.ndarray, work: np.ndarray) -> None:
    """:func:`twist_map_bias` written into ``out`` (6,); ``work`` (3, 3) holds ``dE/dt``."""
    for k in range(6):
        out[k] = 0.0
    if exact:
        euler_rate_matrix_derivative_into(x[3:6], x_dot[3:6], work)
        matvec_into(work, x_dot[3:6], out[3:6])


@njit
def jacobian(x: np.ndarray, packed: np.ndarray, exact: bool) -> np.ndarray:
    """Jacobian ``J(x) = J_inv T(x)`` with ``d_dot = J(x) @ x_dot``."""
    J = np.empty((6, 6))
    jacobian_into(x, packed, exact, J, np.empty((6, 6)), np.empty((6, 6)), np.empty((3, 3)))
    return J


@njit
def jacobian_into(x, packed, exact, J, J_inv, T, R) -> None:
    """:func:`jacobian` written into ``J`` (6, 6), with ``J_inv``, ``T`` (6, 6) and ``R`` (3, 3) as its work
    (no allocation)."""
    twist_jacobian_into(x, packed, J_inv, R)
    twist_map_into(x, exact, T)
    matmul_into(J_inv, T, J)


@njit
def slider_accelerations(x, x_dot, x_ddot, packed, exact):
    """Slider accelerations ``d_ddot`` (m/s^2) for a pose, its rate and its second derivative."""
    R = matrix_from_euler_xyz(x[3:6])
    position = (x[0], x[1], x[2])
    T = twist_map(x, exact)
    twist = matvec(T, x_dot)
    rate = matvec(T, x_ddot) + twist_map_bias(x, x_dot, exact)
    v, w = (twist[0], twist[1], twist[2]), (twist[3], twist[4], twist[5])
    dv, dw = (rate[0], rate[1], rate[2]), (rate[3], rate[4], rate[5])
    out = np.empty(6)
    for i in range(6):
        a, _, e, _ = leg_pose(R, position, packed, i)
        u = leg_rates(a, e, packed, v, w)[2]
        out[i] = leg_accelerations(a, e, packed, u, w, dv, dw)[1]
    return out


@njit
def configuration_measures(x, packed):
    """Cheap health measures of a pose, used for error checks and singularity reports.

    Returns
    -------
    radicand : numpy.ndarray, shape (6,)
        ``l^2 - |r_perp|^2`` per leg (m^2); negative means unreachable.
    transmission : numpy.ndarray, shape (6,)
        ``e_i . s`` per leg; 0 means the link is perpendicular to its rail (singular).
    cos_beta : float
        ``cos(beta)``; 0 is the Euler-angle singularity.
    """
    radicand = np.empty(6)
    transmission = np.empty(6)
    cos_beta = configuration_measures_into(x, packed, radicand, transmission, np.empty((3, 3)))
    return radicand, transmission, cos_beta


@njit
def configuration_measures_into(x, packed, radicand, transmission, R):
    """:func:`configuration_measures` with ``radicand`` and ``transmission`` (6,) written into the given
    arrays and the rotation into ``R`` (3, 3); returns ``cos(beta)``."""
    matrix_from_euler_xyz_into(x[3:6], R)
    position = (x[0], x[1], x[2])
    s = rail_axis(packed)
    for i in range(6):
        _, _, e, radicand_i = leg_pose(R, position, packed, i)
        radicand[i] = radicand_i
        transmission[i] = vec3.dot(e, s)
    return np.cos(x[4])


@njit
def state_status(x, packed, exact, transmission_tol, euler_tol):
    """One cheap check of a pose before a dynamics call; returns a ``STATUS_*`` code.

    Parameters
    ----------
    x : numpy.ndarray, shape (6,)
        Pose (m, rad).
    packed : numpy.ndarray
        Output of :func:`pack_parameters`.
    exact : bool
        Whether the exact Euler-rate map (singular at ``cos(beta) = 0``) is in use.
    transmission_tol, euler_tol : float
        Thresholds on ``|e_i . s|`` and ``|cos(beta)|`` below which the pose is singular.
    """
    for k in range(6):
        if not np.isfinite(x[k]):
            return STATUS_NOT_FINITE
    work = np.empty(21)  # the radicands, the transmissions and the rotation: one allocation
    radicand, transmission = work[0:6], work[6:12]
    cos_beta = configuration_measures_into(x, packed, radicand, transmission, block_view(work, 12, 3, 3))
    for k in range(6):
        if not radicand[k] >= 0.0:
            return STATUS_UNREACHABLE
    for k in range(6):
        if abs(transmission[k]) < transmission_tol:
            return STATUS_LEG_SINGULAR
    if exact and abs(cos_beta) < euler_tol:
        return STATUS_EULER_SINGULAR
    return STATUS_OK


# ---------------------------------------------------------------------- many poses
@njit_parallel
def slider_positions_batch(xs: np.ndarray, packed: np.ndarray) -> np.ndarray:
    """:func:`slider_positions` for many poses, ``xs`` of shape (N, 6); returns (N, 6)."""
    out = np.empty((xs.shape[0], 6))
    for n in prange(xs.shape[0]):
        out[n] = slider_positions(xs[n], packed)
    return out


@njit_parallel
def jacobian_batch(xs: np.ndarray, packed: np.ndarray, exact: bool) -> np.ndarray:
    """:func:`jacobian` for many poses, ``xs`` of shape (N, 6); returns (N, 6, 6)."""
    out = np.empty((xs.shape[0], 6, 6))
    for n in prange(xs.shape[0]):
        out[n] = jacobian(xs[n], packed, exact)
    return out


@njit
def forward_kinematics_newton(d: np.ndarray, guess: np.ndarray, packed: np.ndarray, tol: float, max_iter: int):
    """Pose from slider positions by Newton's method on the inverse kinematics.

    Parameters
    ----------
    d : numpy.ndarray, shape (6,)
        Slider positions (m).
    guess : numpy.ndarray, shape (6,)
        Starting pose (m, rad), e.g. the last known pose.
    packed : numpy.ndarray
        Output of :func:`pack_parameters`.
    tol : float
        Convergence tolerance on ``max |d(x) - d|`` (m).
    max_iter : int
        Maximum number of Newton iterations.

    Returns
    -------
    x : numpy.ndarray, shape (6,)
        Last iterate.
    iterations : int
        Newton steps taken.
    residual : float
        ``max |d(x) - d|`` at ``x`` (m); NaN if an iterate left the workspace.
    """
    x = guess.copy()
    # The iteration's arrays in one allocation: the error (then the step), J, J_inv, T and R. The same
    # operations as ``x - solve(jacobian(x), slider_positions(x) - d)``.
    work = np.empty(6 + 3 * 36 + 9)
    error = work[0:6]
    J, J_inv, T = block_view(work, 6, 6, 6), block_view(work, 42, 6, 6), block_view(work, 78, 6, 6)
    R = block_view(work, 114, 3, 3)
    residual = np.inf
    for it in range(max_iter + 1):
        slider_positions_into(x, packed, error, R)
        for i in range(6):
            error[i] = error[i] - d[i]
        residual = _largest_magnitude(error)
        if not np.isfinite(residual) or residual <= tol or it == max_iter:
            return x, it, residual
        jacobian_into(x, packed, True, J, J_inv, T, R)
        solve_in_place(J, error)
        for i in range(6):
            x[i] = x[i] - error[i]
    return x, max_iter, residual


@njit
def _largest_magnitude(v) -> float:
    """``max |v_i|`` as ``np.max(np.abs(v))`` gives it, NaN if an entry is NaN (without temporary arrays)."""
    largest = abs(v[0])
    for i in range(1, v.shape[0]):
        magnitude = abs(v[i])
        if magnitude > largest or math.isnan(magnitude):
            largest = magnitude
    return largest


@njit_parallel
def state_status_batch(xs, packed, exact, transmission_tol, euler_tol):
    """:func:`state_status` for many poses ``xs`` (N, 6); returns N status codes."""
    out = np.empty(xs.shape[0], dtype=np.int64)
    for n in prange(xs.shape[0]):
        out[n] = state_status(xs[n], packed, exact, transmission_tol, euler_tol)
    return out
