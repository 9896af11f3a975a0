"""The batch integrator :meth:`Mechanism.integrate_held_batch` (issue 26, item 3): N states at once,
bit for bit equal to N single :meth:`Mechanism.integrate_held` calls; a failing row is flagged
(``ok`` False, NaN rows) without stopping the batch; every bad argument is an ``InputError``.
The single call's one compiled call (the kernel both share) equals its step-by-step checks, and its
generated C steps (once the library is at hand; it never builds it) equal numba's."""

from __future__ import annotations

import types

import numpy as np
import pytest
from conftest import random_poses, random_rates

from pus6 import InputError, SingularConfigurationError, UnreachablePoseError
from pus6._native import kernels as native
from pus6.model import mechanism as mechanism_module
from pus6.model.dynamics import MAX_SUBSTEPS

#: Enough states that numba's parallel loop splits them between threads.
N = 64


def _states(mech, seed: int = 5):
    """N random states near home with forces near the holding forces (N) and random wrenches."""
    rng = np.random.default_rng(seed)
    xs, x_dots = random_poses(rng, N), random_rates(rng, N)
    taus = mech.inverse_dynamics_batch(xs, np.zeros((N, 6)), np.zeros((N, 6))) + rng.uniform(-3, 3, (N, 6))
    return xs, x_dots, taus, rng.uniform(-2, 2, (N, 6))


@pytest.mark.parametrize("which", ["mech", "mech_paper", "mech_payload"])
@pytest.mark.parametrize("model_error", [False, True])
@pytest.mark.parametrize("wrench_kind", ["none", "one", "per row"])
@pytest.mark.parametrize(("duration", "substeps"), [(1e-3, 1), (5e-3, 3)])
def test_batch_equals_single_calls(which, model_error, wrench_kind, duration, substeps, request):
    """Every row equals the single call bit for bit: both Euler-rate maps, a payload, a modelling
    error, no wrench / one wrench for all rows / one per row, one and several RK4 steps."""
    mech = request.getfixturevalue(which)
    if model_error:
        mech = mech.with_model_error(0.05, -0.03, 0.1)
    xs, x_dots, taus, wrenches = _states(mech)
    wrench = {"none": None, "one": wrenches[0], "per row": wrenches}[wrench_kind]
    out = mech.integrate_held_batch(xs, x_dots, taus, wrench, duration, substeps)
    assert out.x.shape == out.x_dot.shape == (N, 6) and out.ok.dtype == np.bool_ and out.ok.all()
    for n in range(N):
        w = None if wrench is None else (wrench if wrench.ndim == 1 else wrench[n])
        x, x_dot = mech.integrate_held(xs[n], x_dots[n], taus[n], w, duration, substeps)
        np.testing.assert_array_equal(out.x[n], x)
        np.testing.assert_array_equal(out.x_dot[n], x_dot)
    assert not np.array_equal(out.x, xs)  # the states moved


def test_bad_rows_are_flagged_and_the_others_unchanged(mech):
    """A start pose out of reach, one at the Euler singularity and a state whose RK4 stages leave the
    workspace give ok False and NaN rows (the single call raises for each); every other row equals
    its single call."""
    xs, x_dots, taus, _ = _states(mech)
    xs[3] = [0.5, 0.42, 0.0, 0.0, 0.0, 0.0]  # 0.5 m aside: links of 0.258 m do not reach
    xs[10] = [0.0, 0.42, 0.0, 0.0, np.pi / 2, 0.0]  # cos(beta) = 0
    x_dots[20] = [800.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # 0.4 m aside within the first half step
    bad = [3, 10, 20]
    out = mech.integrate_held_batch(xs, x_dots, taus, None, 1e-3, 1)
    assert np.flatnonzero(~out.ok).tolist() == bad
    assert np.isnan(out.x[bad]).all() and np.isnan(out.x_dot[bad]).all()
    for n in bad:
        with pytest.raises((UnreachablePoseError, SingularConfigurationError)):
            mech.integrate_held(xs[n], x_dots[n], taus[n], None, 1e-3, 1)
    for n in np.flatnonzero(out.ok):
        x, x_dot = mech.integrate_held(xs[n], x_dots[n], taus[n], None, 1e-3, 1)
        np.testing.assert_array_equal(out.x[n], x)
        np.testing.assert_array_equal(out.x_dot[n], x_dot)


def test_empty_batch(mech):
    out = mech.integrate_held_batch(np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6)), None, 1e-3, 1)
    assert out.x.shape == out.x_dot.shape == (0, 6) and out.ok.shape == (0,)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"x_dots": np.zeros((N, 5))}, r"x_dots must have shape \(N, 6\), got shape \(64, 5\)"),
        ({"taus": np.zeros((N - 1, 6))}, r"taus must have the same shape as xs \(64, 6\), got \(63, 6\)"),
        ({"xs": np.zeros(6)}, r"xs must have shape \(N, 6\), got shape \(6,\)"),
        ({"taus": "forces"}, "taus must be an array of real numbers"),
        ({"wrenches": np.zeros(5)}, r"wrenches must have shape \(6,\), got shape \(5,\)"),
        ({"wrenches": np.zeros((N, 7))}, r"wrenches must have shape \(N, 6\), got shape \(64, 7\)"),
        ({"wrenches": np.zeros((2, 6))}, r"wrenches must have the same shape as xs \(64, 6\), got \(2, 6\)"),
        ({"duration": 0.0}, "duration must be a positive finite number of seconds, got 0.0"),
        ({"duration": -1e-3}, "duration must be a positive finite number of seconds, got -0.001"),
        ({"duration": float("nan")}, "duration must be a positive finite number of seconds, got nan"),
        ({"duration": float("inf")}, "duration must be a positive finite number of seconds, got inf"),
        ({"duration": True}, "duration must be a positive finite number of seconds, got True"),
        ({"duration": "1 ms"}, "duration must be a positive finite number of seconds, got '1 ms'"),
        ({"substeps": 0}, "substeps must be an integer from 1 to 1000000, got 0"),
        ({"substeps": 2.5}, "substeps must be an integer from 1 to 1000000, got 2.5"),
        ({"substeps": True}, "substeps must be an integer from 1 to 1000000, got True"),
        ({"substeps": MAX_SUBSTEPS + 1}, "substeps must be an integer from 1 to 1000000, got 1000001"),
    ],
)
def test_input_errors_name_the_bad_value(mech, change, message):
    xs, x_dots, taus, wrenches = _states(mech)
    args = {"xs": xs, "x_dots": x_dots, "taus": taus, "wrenches": wrenches, "duration": 1e-3, "substeps": 1} | change
    with pytest.raises(InputError, match=message):
        mech.integrate_held_batch(**args)


@pytest.mark.parametrize("name", ["xs", "x_dots", "taus", "wrenches"])
def test_non_finite_input_rows_are_errors(mech, name):
    """NaN in an input is an error naming the argument and the row, not a flagged row."""
    args = dict(zip(("xs", "x_dots", "taus", "wrenches"), _states(mech), strict=True))
    args[name][7, 2] = np.nan
    with pytest.raises(InputError, match=rf"{name} contains NaN or inf in row\(s\) \[7\]"):
        mech.integrate_held_batch(**args, duration=1e-3, substeps=1)


# ---------------------------------------------------------------------------- the single call's one compiled call
def _slow_path(monkeypatch):
    """Make :meth:`Mechanism.integrate_held` take its step-by-step checks for every argument."""
    monkeypatch.setattr(mechanism_module, "_plain_held", lambda *args: False)


@pytest.mark.parametrize("wrench_kind", ["none", "given"])
def test_single_call_fast_path_equals_the_checked_path(mech_payload, monkeypatch, wrench_kind):
    """float64 vectors take one compiled call (checks and RK4); its results equal those of the
    step-by-step checks bit for bit, and so do those of lists (which take the checks)."""
    mech = mech_payload.with_model_error(0.05, 0.05, 0.05)
    xs, x_dots, taus, wrenches = _states(mech)
    args = [(xs[n], x_dots[n], taus[n], None if wrench_kind == "none" else wrenches[n]) for n in range(8)]
    assert all(mechanism_module._plain_held(*a, 2e-3, 2) for a in args)
    assert not mechanism_module._plain_held(xs[0].tolist(), x_dots[0], taus[0], None, 2e-3, 2)
    assert not mechanism_module._plain_held(xs[0].astype(np.float32), x_dots[0], taus[0], None, 2e-3, 2)
    assert not mechanism_module._plain_held(xs[0], x_dots[0], taus[0], None, 2, 2)
    fast = [mech.integrate_held(*a, 2e-3, 2) for a in args]
    lists = [mech.integrate_held(*(None if v is None else v.tolist() for v in a), 2e-3, 2) for a in args]
    _slow_path(monkeypatch)
    slow = [mech.integrate_held(*a, 2e-3, 2) for a in args]
    for f, li, s in zip(fast, lists, slow, strict=True):
        for k in range(2):
            np.testing.assert_array_equal(f[k], s[k])
            np.testing.assert_array_equal(li[k], s[k])


def _error(call):
    try:
        call()
    except Exception as exc:  # noqa: BLE001 - the test compares whatever is raised
        return type(exc), str(exc)
    return None


def test_single_call_errors_are_those_of_the_checked_path(mech, monkeypatch):
    """Where the one compiled call reports a problem, the step-by-step checks word it: the same
    exception and message as without the fast path, for bad poses, a stage leaving the workspace
    and NaN in each argument."""
    xs, x_dots, taus, _wrenches = _states(mech)
    cases = [
        ([0.5, 0.42, 0.0, 0.0, 0.0, 0.0], x_dots[0], taus[0], None),
        ([0.0, 0.42, 0.0, 0.0, np.pi / 2, 0.0], x_dots[0], taus[0], None),
        (xs[1], [800.0, 0.0, 0.0, 0.0, 0.0, 0.0], taus[1], None),
        (xs[2], [0.0, np.nan, 0.0, 0.0, 0.0, 0.0], taus[2], None),
        (xs[3], x_dots[3], [np.inf] * 6, None),
        (xs[4], x_dots[4], taus[4], [0.0, 0.0, np.nan, 0.0, 0.0, 0.0]),
    ]
    calls = [[np.asarray(v, dtype=float) if v is not None else None for v in case] for case in cases]
    fast = [_error(lambda c=c: mech.integrate_held(*c, 1e-3, 1)) for c in calls]
    _slow_path(monkeypatch)
    slow = [_error(lambda c=c: mech.integrate_held(*c, 1e-3, 1)) for c in calls]
    assert all(f is not None for f in fast)
    assert [f[0] for f in fast] == [UnreachablePoseError, SingularConfigurationError, UnreachablePoseError,
                                    InputError, InputError, InputError]
    assert fast == slow


def test_single_call_takes_the_generated_steps_once_at_hand_with_numbas_bits(mech_payload, monkeypatch):
    """With the generated C library at hand, the single call's RK4 steps are its ``loop_rk4_step`` (the
    address is then known), and every result equals numba's steps (address 0) bit for bit."""
    exact = mech_payload.kernel_data().exact
    if not native.kernel_addresses(exact).all():
        pytest.skip(f"no generated C kernels here: {native.unavailable_reason()}")
    mech = mech_payload.with_model_error(0.05, -0.03, 0.1)
    xs, x_dots, taus, wrenches = _states(mech)
    monkeypatch.setattr(mechanism_module, "_RK4_STEP_ADDRESSES", {})
    generated = [mech.integrate_held(xs[n], x_dots[n], taus[n], wrenches[n], 3e-3, 3) for n in range(N)]
    assert mechanism_module._RK4_STEP_ADDRESSES[exact] == native.kernel_addresses(exact)[mechanism_module._RK4_STEP]
    monkeypatch.setattr(mechanism_module, "_rk4_step_address", lambda exact: 0)
    for n in range(N):
        x, x_dot = mech.integrate_held(xs[n], x_dots[n], taus[n], wrenches[n], 3e-3, 3)
        np.testing.assert_array_equal(generated[n][0], x)
        np.testing.assert_array_equal(generated[n][1], x_dot)


class _NeverLoaded:
    """Stands in for the library's loader: never loaded in this process, and fails the test if called."""

    def cache_info(self):
        return types.SimpleNamespace(currsize=0)

    def __call__(self):
        raise AssertionError("the single call tried to build or load the generated C library")


def test_single_call_never_builds_the_library(mech, monkeypatch):
    """Without the library at hand (not loaded, not in the cache folder) the single call takes numba's
    steps and neither builds nor loads it; it asks again on a later call."""
    monkeypatch.setattr(native, "_load", _NeverLoaded())
    monkeypatch.setattr(native, "_library_ready", lambda: False)
    monkeypatch.setattr(mechanism_module, "_RK4_STEP_ADDRESSES", {})
    xs, x_dots, taus, _wrenches = _states(mech)
    x, _x_dot = mech.integrate_held(xs[0], x_dots[0], taus[0], None, 1e-3, 1)
    assert np.isfinite(x).all() and not np.array_equal(x, xs[0])
    assert mechanism_module._RK4_STEP_ADDRESSES == {}
