"""Every error path of the Mechanism façade: reach, stroke, singularities, bad inputs, solver
failure, bad options. Errors are pus6 exceptions whose messages name what is wrong."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import HOME, radicands

from pus6 import (
    ConvergenceError,
    InputError,
    Mechanism,
    ModelError,
    ParameterError,
    Pus6Error,
    SingularConfigurationError,
    UnreachablePoseError,
)

Z = np.zeros(6)


# ---------------------------------------------------------------------------- reach and stroke
@pytest.mark.parametrize(
    "x",
    [HOME + [0.3, 0, 0, 0, 0, 0], HOME + [0, 0, -0.25, 0, 0, 0], HOME + [0.15, 0, 0.15, 0, 0, 0]],
    ids=["px", "pz", "diagonal"],
)
def test_unreachable_pose_names_the_legs_and_pose(mech, params, x):
    """A pose some links cannot reach raises UnreachablePoseError; .legs are exactly the legs
    whose S joint is farther than l from the rail axis (computed in the test), .pose is x."""
    expected = tuple(int(i) + 1 for i in np.flatnonzero(radicands(params, x) < 0))
    assert expected  # the pose really is out of reach for some leg
    assert len(expected) < 6  # and reachable for others: the legs are told apart
    for call in (
        lambda: mech.inverse_kinematics(x),
        lambda: mech.jacobian(x),
        lambda: mech.mass_matrix(x),
        lambda: mech.forward_dynamics(x, Z, Z),
        lambda: mech.inverse_dynamics(x, Z, Z),
        lambda: mech.potential_energy(x),
    ):
        with pytest.raises(UnreachablePoseError) as info:
            call()
        assert info.value.legs == expected
        np.testing.assert_array_equal(info.value.pose, x)
        message = str(info.value)
        assert all(str(i) in message for i in expected)
        assert "pose [" + ", ".join(f"{v:.6g}" for v in x) + "]" in message  # quoted, 6 digits
    # reach_margin reports the same legs as negative, without raising.
    assert tuple(int(i) + 1 for i in np.flatnonzero(mech.reach_margin(x) < 0)) == expected


def test_stroke_limits_raise_unreachable(params):
    """Sliders outside [stroke_min, stroke_max] make a pose unreachable, naming those sliders."""
    mech = Mechanism(params.replace(stroke_min=0.0, stroke_max=0.05))
    with pytest.raises(UnreachablePoseError, match="stroke") as info:
        mech.inverse_kinematics(HOME)  # every d_i ~ 0.100 m > 0.05 m
    assert info.value.legs == (1, 2, 3, 4, 5, 6)
    # Lowering the platform by 6 cm brings all sliders to ~0.04 m, inside the stroke.
    d = mech.inverse_kinematics(HOME - [0, 0.06, 0, 0, 0, 0])
    np.testing.assert_allclose(d, 0.04, atol=2e-6)
    # Tilting so that some sliders go below 0: only those are named.
    mech2 = Mechanism(params.replace(stroke_min=0.099, stroke_max=0.2))
    x = HOME + [0, 0, 0, 0.1, 0, 0]
    d_free = Mechanism(params).inverse_kinematics(x)
    low = tuple(int(i) + 1 for i in np.flatnonzero(d_free < 0.099))
    assert 0 < len(low) < 6
    with pytest.raises(UnreachablePoseError) as info:
        mech2.inverse_kinematics(x)
    assert info.value.legs == low


# ---------------------------------------------------------------------------- singularities
def test_euler_singularity_exact_map_only(mech, mech_paper):
    """cos(beta) = 0 is singular for the exact Euler map (reason "euler") but not for the paper
    map, whose coordinates are the angular velocity itself."""
    x = HOME + [0, 0, 0, 0.1, np.pi / 2, 0.2]
    for call in (lambda m: m.jacobian(x), lambda m: m.mass_matrix(x), lambda m: m.forward_dynamics(x, Z, Z)):
        with pytest.raises(SingularConfigurationError, match="Euler") as info:
            call(mech)
        assert info.value.reason == "euler"
        np.testing.assert_array_equal(info.value.pose, x)
        call(mech_paper)  # no error
    assert np.linalg.matrix_rank(mech_paper.mass_matrix(x)) == 6


def _pose_at_leg_singularity(params, target: float) -> np.ndarray:
    """Move the platform along +x until the first leg's radicand l^2 - |r_perp|^2 equals target
    (bisection in the test): that link is then perpendicular to its rail up to ~target/l^2."""
    lo, hi = 0.0, 0.3
    direction = np.array([1.0, 0, 0, 0, 0, 0])
    assert radicands(params, HOME + hi * direction).min() < 0 < radicands(params, HOME).min()
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if radicands(params, HOME + mid * direction).min() > target:
            lo = mid
        else:
            hi = mid
    return HOME + lo * direction


def test_leg_perpendicular_to_rail_is_singular(mech, params):
    """With the rising-link root, e_i . s = sqrt(radicand)/l: at the edge of reach a link is
    horizontal, perpendicular to its vertical rail (Eq. 6), and the façade reports reason "leg"."""
    x = _pose_at_leg_singularity(params, 0.2 * params.link_length**2 * 1e-12)
    rad = radicands(params, x)
    leg = int(np.argmin(rad)) + 1
    assert 0 < rad.min() < 1e-12 * params.link_length**2
    for call in (lambda: mech.inverse_kinematics(x), lambda: mech.forward_dynamics(x, Z, Z)):
        with pytest.raises(SingularConfigurationError) as info:
            call()
        assert info.value.reason == "leg"
        assert re.search(rf"link\(s\) {leg}\b", str(info.value))
    # Slightly inside the workspace the pose is legal but ill-conditioned, and e . s is small.
    near = _pose_at_leg_singularity(params, 1e-6 * params.link_length**2)
    assert mech.transmission(near)[leg - 1] == pytest.approx(1e-3, rel=1e-3)
    assert mech.condition_number(near) > 100 * mech.condition_number(HOME)
    unchecked = Mechanism(params, condition_warning=np.inf, condition_limit=np.inf)
    assert np.abs(unchecked.jacobian(near)[leg - 1]).max() > 500  # d_dot = e.v_a / (e.s) blows up
    # ... which is beyond the default conditioning limit (pus6.model.conditioning).
    with pytest.raises(SingularConfigurationError, match=rf"leg {leg} has the smallest") as info:
        mech.jacobian(near)
    assert info.value.reason == "condition" and info.value.condition > mech.condition_limit


# ---------------------------------------------------------------------------- bad inputs
BAD = {
    "nan": [np.nan, 0.42, 0, 0, 0, 0],
    "inf": [0, 0.42, 0, np.inf, 0, 0],
    "short": [0, 0.42, 0, 0, 0],
    "column": np.zeros((6, 1)),
    "text": "home",
    "none": None,  # only for required arguments (None means "default" for wrench and guess)
}


def _names_argument(message: str, name: str) -> bool:
    return re.search(rf"(?<![\w.]){re.escape(name)}(?![\w])", message) is not None


VECTOR_CALLS = [
    ("x", lambda m, b: m.inverse_kinematics(b)),
    ("x", lambda m, b: m.jacobian(b)),
    ("x", lambda m, b: m.mass_matrix(b)),
    ("x", lambda m, b: m.forward_dynamics(b, Z, Z)),
    ("x_dot", lambda m, b: m.forward_dynamics(HOME, b, Z)),
    ("tau", lambda m, b: m.forward_dynamics(HOME, Z, b)),
    ("wrench", lambda m, b: m.forward_dynamics(HOME, Z, Z, b)),
    ("x_dot", lambda m, b: m.inverse_dynamics(HOME, b, Z)),
    ("x_ddot", lambda m, b: m.inverse_dynamics(HOME, Z, b)),
    ("wrench", lambda m, b: m.inverse_dynamics(HOME, Z, Z, b)),
    ("x_dot", lambda m, b: m.coriolis(HOME, b)),
    ("x_dot", lambda m, b: m.kinetic_energy(HOME, b)),
    ("d", lambda m, b: m.forward_kinematics(b)),
    ("guess", lambda m, b: m.forward_kinematics(np.full(6, 0.1), guess=b)),
]
VECTOR_CASES = [
    pytest.param(name, call, bad, id=f"{name}-{i}-{bad}")
    for i, (name, call) in enumerate(VECTOR_CALLS)
    for bad in BAD
    if not (bad == "none" and name in ("wrench", "guess"))
]


@pytest.mark.parametrize("name, call, bad", VECTOR_CASES)
def test_bad_vectors_raise_input_error_naming_the_argument(mech, name, call, bad):
    """NaN, inf, wrong shape or non-numeric arguments raise InputError (a ValueError) naming them."""
    with pytest.raises(InputError) as info:
        call(mech, BAD[bad])
    assert isinstance(info.value, ValueError)
    assert _names_argument(str(info.value), name), str(info.value)


def _batch_calls():
    good = np.tile(HOME, (4, 1))
    zeros = np.zeros((4, 6))
    return [
        ("xs", lambda m, b: m.inverse_kinematics_batch(b)),
        ("xs", lambda m, b: m.jacobian_batch(b)),
        ("xs", lambda m, b: m.mass_matrix_batch(b)),
        ("xs", lambda m, b: m.forward_dynamics_batch(b, zeros, zeros)),
        ("x_dots", lambda m, b: m.forward_dynamics_batch(good, b, zeros)),
        ("taus", lambda m, b: m.forward_dynamics_batch(good, zeros, b)),
        ("wrenches", lambda m, b: m.forward_dynamics_batch(good, zeros, zeros, b)),
        ("xs", lambda m, b: m.inverse_dynamics_batch(b, zeros, zeros)),
        ("x_dots", lambda m, b: m.inverse_dynamics_batch(good, b, zeros)),
        ("x_ddots", lambda m, b: m.inverse_dynamics_batch(good, zeros, b)),
        ("wrenches", lambda m, b: m.inverse_dynamics_batch(good, zeros, zeros, b)),
    ]


def _bad_batches():
    nan_row = np.tile(HOME, (4, 1))
    nan_row[2, 4] = np.nan
    inf_row = np.tile(HOME, (4, 1))
    inf_row[1, 0] = -np.inf
    return {"nan_row": nan_row, "inf_row": inf_row, "five_columns": np.zeros((4, 5)), "one_pose": HOME, "text": "xs"}


@pytest.mark.parametrize("bad", list(_bad_batches()))
@pytest.mark.parametrize("name, call", _batch_calls(), ids=[f"{n}-{i}" for i, (n, _) in enumerate(_batch_calls())])
def test_bad_batches_raise_input_error_naming_the_argument(mech, name, call, bad):
    """Batch arrays must be finite, of shape (N, 6); the message names the argument (and the row)."""
    value = _bad_batches()[bad]
    with pytest.raises(InputError) as info:
        call(mech, value)
    message = str(info.value)
    assert _names_argument(message, name), message
    if bad == "nan_row":
        assert "2" in message
    if bad == "inf_row":
        assert "1" in message


def test_unreachable_row_in_batch_is_named(mech):
    """An unreachable pose in a batch raises UnreachablePoseError naming the row and the legs."""
    xs = np.tile(HOME, (5, 1))
    xs[3, 0] = 0.3
    for call in (mech.inverse_kinematics_batch, mech.jacobian_batch, mech.mass_matrix_batch):
        with pytest.raises(UnreachablePoseError, match=re.escape("xs[3]")) as info:
            call(xs)
        assert info.value.legs
        np.testing.assert_array_equal(info.value.pose, xs[3])


# ---------------------------------------------------------------------------- batch error paths match the single calls
def test_batch_respects_stroke_limits_like_single_call(params):
    """inverse_kinematics_batch must reject poses outside the stroke, as inverse_kinematics does."""
    mech = Mechanism(params.replace(stroke_min=0.0, stroke_max=0.05))
    with pytest.raises(UnreachablePoseError):
        mech.inverse_kinematics(HOME)
    xs = np.tile(HOME - [0, 0.06, 0, 0, 0, 0], (3, 1))
    mech.inverse_kinematics_batch(xs)  # all sliders at ~0.04 m: inside
    xs[2] = HOME
    with pytest.raises(UnreachablePoseError, match=re.escape("xs[2]")) as info:
        mech.inverse_kinematics_batch(xs)
    assert info.value.legs == (1, 2, 3, 4, 5, 6)


@pytest.mark.parametrize("reason", ["euler", "leg"])
@pytest.mark.parametrize(
    "method", ["jacobian_batch", "mass_matrix_batch", "forward_dynamics_batch", "inverse_dynamics_batch"]
)
def test_batch_reports_singularity_like_single_call(mech, params, method, reason):
    """A batch row at a singular pose (cos(beta) = 0 with the exact map, or a link perpendicular
    to its rail) must raise SingularConfigurationError with the same reason as the single-state
    call, not return a rank-deficient M / J or garbage forces."""
    xs = np.tile(HOME, (3, 1))
    if reason == "euler":
        xs[1, 4] = np.pi / 2
    else:
        xs[1] = _pose_at_leg_singularity(params, 0.2 * params.link_length**2 * 1e-12)
    with pytest.raises(SingularConfigurationError) as single:
        mech.mass_matrix(xs[1])
    assert single.value.reason == reason
    args = (xs,) if method in ("jacobian_batch", "mass_matrix_batch") else (xs, np.zeros((3, 6)), np.zeros((3, 6)))
    with pytest.raises(SingularConfigurationError) as info:
        getattr(mech, method)(*args)
    assert info.value.reason == reason


@pytest.mark.parametrize("rows", [2, 4], ids=["shorter", "longer"])
@pytest.mark.parametrize("position", [1, 2, 3], ids=["second", "third", "wrenches"])
@pytest.mark.parametrize("method", ["forward_dynamics_batch", "inverse_dynamics_batch"])
def test_batch_rejects_mismatched_lengths(mech, method, position, rows):
    """Batch arguments with a different number of rows than xs must raise InputError naming the
    argument, not be silently truncated or read past their end by the kernels."""
    names = {
        "forward_dynamics_batch": ["x_dots", "taus", "wrenches"],
        "inverse_dynamics_batch": ["x_dots", "x_ddots", "wrenches"],
    }
    args = [np.tile(HOME, (3, 1)), np.zeros((3, 6)), np.zeros((3, 6)), np.zeros((3, 6))]
    args[position] = np.zeros((rows, 6))
    with pytest.raises(InputError) as info:
        getattr(mech, method)(*args)
    assert _names_argument(str(info.value), names[method][position - 1]), str(info.value)


# ---------------------------------------------------------------------------- solver and options
@pytest.mark.parametrize(
    "d", [[0.0, 0.0, 0.0, 1.0, 1.0, 1.0], [0.1, 0.1, 0.1, 0.1, 0.1, 0.6]], ids=["split", "one-high"]
)
def test_forward_kinematics_of_impossible_sliders_raises_convergence_error(mech, d):
    """Slider positions no pose produces make Newton fail: each S joint lies 0 to l = 0.258 m above
    its slider, so joints would be >= 0.74 m (split) or >= 0.24 m (one-high) apart vertically, on a
    platform whose joints are at most 0.16 m apart."""
    with pytest.raises(ConvergenceError, match="did not converge"):
        mech.forward_kinematics(d)


def test_forward_kinematics_iteration_budget(mech):
    """With too few Newton steps for the tolerance, FK reports non-convergence."""
    d = mech.inverse_kinematics(HOME + [0.015, 0.01, -0.015, 0.12, -0.1, 0.13])
    with pytest.raises(ConvergenceError, match="residual"):
        mech.forward_kinematics(d, max_iter=1)


def test_invalid_options_raise_parameter_error():
    """Unknown Euler-rate option and modelling errors <= -1 (non-positive mass) are rejected."""
    with pytest.raises(ParameterError, match="euler_rates"):
        Mechanism.paper(euler_rates="approximate")
    with pytest.raises(ParameterError, match="eps_M"):
        ModelError(eps_M=-2)
    with pytest.raises(ParameterError, match="eps_C"):
        ModelError(eps_C=np.nan)
    with pytest.raises(ParameterError, match="eps_G"):
        Mechanism.paper().with_model_error(eps_G=-1.0)


def test_error_hierarchy():
    """All pus6 errors derive from Pus6Error; argument errors are ValueErrors."""
    for cls in (ParameterError, InputError, UnreachablePoseError, SingularConfigurationError, ConvergenceError):
        assert issubclass(cls, Pus6Error)
    for cls in (ParameterError, InputError, UnreachablePoseError, SingularConfigurationError):
        assert issubclass(cls, ValueError)
