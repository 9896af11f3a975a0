"""Rotation matrices, Euler-rate maps (intrinsic x-y'-z'', SPEC.md §1) and the skew matrix.

``R = Rx(alpha) Ry(beta) Rz(gamma)``; the world-frame angular velocity is
``omega = E(alpha, beta) [alpha_dot, beta_dot, gamma_dot]``. All functions take angles in rad.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit

__all__ = [
    "matrix_from_euler_xyz",
    "matrix_from_euler_xyz_into",
    "euler_rate_matrix",
    "euler_rate_matrix_into",
    "euler_rates_from_angular_into",
    "euler_rate_matrix_derivative",
    "euler_rate_matrix_derivative_into",
    "skew",
]


@njit
def matrix_from_euler_xyz(angles: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R = Rx(alpha) Ry(beta) Rz(gamma)``.

    Parameters
    ----------
    angles : numpy.ndarray, shape (3,)
        ``[alpha, beta, gamma]`` (rad).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        Maps platform-frame vectors to the world frame.
    """
    R = np.empty((3, 3))
    matrix_from_euler_xyz_into(angles, R)
    return R


@njit
def matrix_from_euler_xyz_into(angles: np.ndarray, R: np.ndarray) -> None:
    """:func:`matrix_from_euler_xyz` written into ``R`` (3, 3) (no allocation)."""
    ca, sa = np.cos(angles[0]), np.sin(angles[0])
    cb, sb = np.cos(angles[1]), np.sin(angles[1])
    cg, sg = np.cos(angles[2]), np.sin(angles[2])
    R[0, 0] = cb * cg
    R[0, 1] = -cb * sg
    R[0, 2] = sb
    R[1, 0] = ca * sg + sa * sb * cg
    R[1, 1] = ca * cg - sa * sb * sg
    R[1, 2] = -sa * cb
    R[2, 0] = sa * sg - ca * sb * cg
    R[2, 1] = sa * cg + ca * sb * sg
    R[2, 2] = ca * cb


@njit
def euler_rate_matrix(angles: np.ndarray) -> np.ndarray:
    """Map ``E`` from Euler-angle rates to the world-frame angular velocity, ``omega = E rates``.

    Parameters
    ----------
    angles : numpy.ndarray, shape (3,)
        ``[alpha, beta, gamma]`` (rad); ``E`` does not depend on ``gamma``.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        ``[[1, 0, sin b], [0, cos a, -sin a cos b], [0, sin a, cos a cos b]]``; singular at
        ``cos(beta) = 0``.
    """
    E = np.empty((3, 3))
    euler_rate_matrix_into(angles, E)
    return E


@njit
def euler_rate_matrix_into(angles: np.ndarray, E: np.ndarray) -> None:
    """:func:`euler_rate_matrix` written into ``E`` (3, 3), zeros included (no allocation)."""
    ca, sa = np.cos(angles[0]), np.sin(angles[0])
    cb, sb = np.cos(angles[1]), np.sin(angles[1])
    E[0, 0] = 1.0
    E[0, 1] = 0.0
    E[0, 2] = sb
    E[1, 0] = 0.0
    E[1, 1] = ca
    E[1, 2] = -sa * cb
    E[2, 0] = 0.0
    E[2, 1] = sa
    E[2, 2] = ca * cb


@njit
def euler_rates_from_angular_into(angles: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
    """Solve ``E(angles) out = omega`` (:func:`euler_rate_matrix`) in closed form, into ``out`` (3,).

    ``det E = cos(beta)`` and ``E^-1 = [[cb, sa sb, -ca sb], [0, ca cb, sa cb], [0, -sa, ca]] / cb``.
    Used both for rates (rad/s from rad/s) and accelerations (rad/s^2 from rad/s^2). At the
    Euler singularity ``cos(beta) = 0`` the result is not finite. ``out`` may be ``omega``.
    """
    ca, sa = np.cos(angles[0]), np.sin(angles[0])
    cb, sb = np.cos(angles[1]), np.sin(angles[1])
    w0, w1, w2 = omega[0], omega[1], omega[2]
    out[0] = w0 + sb * (sa * w1 - ca * w2) / cb
    out[1] = ca * w1 + sa * w2
    out[2] = (ca * w2 - sa * w1) / cb


@njit
def euler_rate_matrix_derivative(angles: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """Time derivative ``dE/dt`` of :func:`euler_rate_matrix` along the angle rates.

    Parameters
    ----------
    angles : numpy.ndarray, shape (3,)
        ``[alpha, beta, gamma]`` (rad).
    rates : numpy.ndarray, shape (3,)
        ``[alpha_dot, beta_dot, gamma_dot]`` (rad/s).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        ``dE/dt`` (1/s); ``dE/dt @ rates`` is the velocity-product part of the angular
        acceleration.
    """
    Ed = np.empty((3, 3))
    euler_rate_matrix_derivative_into(angles, rates, Ed)
    return Ed


@njit
def euler_rate_matrix_derivative_into(angles: np.ndarray, rates: np.ndarray, Ed: np.ndarray) -> None:
    """:func:`euler_rate_matrix_derivative` written into ``Ed`` (3, 3), zeros included (no allocation)."""
    ca, sa = np.cos(angles[0]), np.sin(angles[0])
    cb, sb = np.cos(angles[1]), np.sin(angles[1])
    ad, bd = rates[0], rates[1]
    for r in range(3):
        Ed[r, 0] = 0.0
    Ed[0, 1] = 0.0
    Ed[0, 2] = cb * bd
    Ed[1, 1] = -sa * ad
    Ed[1, 2] = -ca * cb * ad + sa * sb * bd
    Ed[2, 1] = ca * ad
    Ed[2, 2] = -sa * cb * ad - ca * sb * bd


@njit
def skew(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric cross-product matrix: ``skew(a) @ b == np.cross(a, b)``.

    Parameters
    ----------
    v : numpy.ndarray, shape (3,)

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    S = np.zeros((3, 3))
    S[0, 1] = -v[2]
    S[0, 2] = v[1]
    S[1, 0] = v[2]
    S[1, 2] = -v[0]
    S[2, 0] = -v[1]
    S[2, 1] = v[0]
    return S

