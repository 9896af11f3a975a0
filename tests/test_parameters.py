"""Mechanism parameters (SPEC.md §1-2): Table 1 mapping, defaults, TOML files, validation."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from conftest import G0, HOME, PAYLOAD

from pus6 import Mechanism, MechanismParameters, ParameterError


def _fields(p: MechanismParameters) -> dict:
    return {f.name: getattr(p, f.name) for f in dataclasses.fields(p)}


def test_table1_maps_to_world_as_Y_Z_X(params):
    """Table 1 (X, Y, Z) maps to the world as (x, y, z) = (Y, Z, X), mm -> m: checked on legs 1 and 4."""
    np.testing.assert_allclose(params.rail_points[0], np.array([-24.99, 73.53, 133.68]) / 1000, rtol=0, atol=1e-15)
    np.testing.assert_allclose(params.rail_points[3], np.array([103.27, 73.53, -88.48]) / 1000, rtol=0, atol=1e-15)
    # S joints at home: A_1 = (-51.30, 420, 61.38) mm, A_4 = (27.50, 420, -75.12) mm, minus P_home.
    np.testing.assert_allclose(params.platform_joints[0], np.array([-51.30, 0.0, 61.38]) / 1000, rtol=0, atol=1e-15)
    np.testing.assert_allclose(params.platform_joints[3], np.array([27.50, 0.0, -75.12]) / 1000, rtol=0, atol=1e-15)
    # All platform joints lie in the platform's local y = 0 plane; all rails start at y = 73.53 mm.
    np.testing.assert_allclose(params.platform_joints[:, 1], 0.0, atol=1e-15)
    np.testing.assert_allclose(params.rail_points[:, 1], 0.07353, atol=1e-15)


def test_paper_masses_inertias_and_conventions(params):
    """Defaults of SPEC.md §2: masses, inertias (largest about the disc normal y), vertical rails,
    gravity 9.80665 along -y, home P_y = 0.42 m = Table 1's zA."""
    assert params.link_length == 0.2582
    assert params.platform_mass == 1.734
    assert params.slider_mass == 0.719
    assert params.link_mass == 0.171
    np.testing.assert_array_equal(params.platform_inertia, np.diag([3.486e-3, 6.620e-3, 3.486e-3]))
    assert np.argmax(np.diag(params.platform_inertia)) == 1
    assert (params.link_inertia_transverse, params.link_inertia_axial) == (0.8e-3, 0.2e-3)
    np.testing.assert_array_equal(params.rail_axis, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(params.gravity, [0.0, -G0, 0.0])
    np.testing.assert_array_equal(params.home_pose, HOME)
    assert params.payload_mass == 0.0
    assert params.stroke_min == -np.inf and params.stroke_max == np.inf
    assert params.total_mass == pytest.approx(1.734 + 6 * (0.719 + 0.171), rel=1e-15)


def test_table_mirror_symmetry(params):
    """The geometry is mirror-symmetric about the world plane x = 0 with leg pairs 1<->2, 3<->6,
    4<->5 (the basis of the Section 5.1 motor swaps)."""
    mirror = np.array([-1.0, 1.0, 1.0])
    pairs = [1, 0, 5, 4, 3, 2]
    np.testing.assert_allclose(params.rail_points[pairs] * mirror, params.rail_points, atol=1e-15)
    np.testing.assert_allclose(params.platform_joints[pairs] * mirror, params.platform_joints, atol=1e-15)


def test_payload_total_mass(payload_params):
    """The payload's mass adds to the carried mass."""
    assert payload_params.total_mass == pytest.approx(1.734 + 3.0 + 6 * (0.719 + 0.171), rel=1e-15)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        dict(PAYLOAD, stroke_min=-0.05, stroke_max=0.4, link_length=0.26, gravity=[0.0, -9.81, 0.0]),
    ],
    ids=["paper", "modified"],
)
def test_toml_round_trip_is_exact(tmp_path, changes):
    """to_toml then from_toml gives back every field bit for bit (infinite strokes included)."""
    p = MechanismParameters.paper().replace(**changes)
    path = tmp_path / "mech.toml"
    p.to_toml(path)
    q = MechanismParameters.from_toml(path)
    for name, value in _fields(p).items():
        np.testing.assert_array_equal(getattr(q, name), value, err_msg=name)
    # A mechanism built from the file computes the very same numbers.
    np.testing.assert_array_equal(Mechanism(q).inverse_kinematics(HOME), Mechanism(p).inverse_kinematics(HOME))


def test_toml_partial_file_takes_paper_defaults(tmp_path):
    """A TOML file may override a subset; the rest are the paper's values."""
    path = tmp_path / "partial.toml"
    path.write_text("[mechanism]\nplatform_mass = 2.5\npayload_com = [0.0, 0.05, 0.0]\n")
    p = MechanismParameters.from_toml(path)
    assert p.platform_mass == 2.5
    np.testing.assert_array_equal(p.payload_com, [0.0, 0.05, 0.0])
    np.testing.assert_array_equal(p.rail_points, MechanismParameters.paper().rail_points)


@pytest.mark.parametrize("text", ["[mechanism]\nplatfrom_mass = 2.0\n", "platfrom_mass = 2.0\n"], ids=["table", "top"])
def test_toml_unknown_key_is_rejected(tmp_path, text):
    """A misspelt key in a parameter file raises ParameterError naming the key and the file."""
    path = tmp_path / "typo.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match="platfrom_mass") as info:
        MechanismParameters.from_toml(path)
    assert "typo.toml" in str(info.value)


def test_toml_keys_outside_the_mechanism_table_are_not_silently_ignored(tmp_path):
    """A parameter written above the [mechanism] header is a top-level key that from_toml never
    reads: it must be reported, not silently replaced by the paper's value."""
    path = tmp_path / "stray.toml"
    path.write_text("platform_mass = 2.0\n[mechanism]\nlink_mass = 0.2\n")
    with pytest.raises(ParameterError, match="platform_mass"):
        MechanismParameters.from_toml(path)


def test_toml_invalid_value_names_file_and_parameter(tmp_path):
    """A bad value in a file is reported with the file name and the parameter."""
    path = tmp_path / "bad.toml"
    path.write_text("[mechanism]\nslider_mass = -1.0\n")
    with pytest.raises(ParameterError, match="slider_mass") as info:
        MechanismParameters.from_toml(path)
    assert "bad.toml" in str(info.value)


def test_toml_missing_or_malformed_file(tmp_path):
    """Missing and syntactically broken files raise ParameterError."""
    with pytest.raises(ParameterError, match="not found"):
        MechanismParameters.from_toml(tmp_path / "nope.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[mechanism\nplatform_mass = \n")
    with pytest.raises(ParameterError, match="broken.toml"):
        MechanismParameters.from_toml(broken)


@pytest.mark.parametrize(
    "changes, name",
    [
        (dict(platform_mass=-1.0), "platform_mass"),
        (dict(slider_mass=0.0), "slider_mass"),
        (dict(link_mass=-0.171), "link_mass"),
        (dict(payload_mass=-3.0), "payload_mass"),
        (dict(platform_mass="heavy"), "platform_mass"),
        (dict(link_length=-0.2582), "link_length"),
        (dict(link_inertia_transverse=0.0), "link_inertia_transverse"),
        (dict(platform_inertia=np.diag([3.486e-3, -6.62e-3, 3.486e-3])), "platform_inertia"),
        (dict(platform_inertia=[[1e-3, 5e-4, 0], [0, 1e-3, 0], [0, 0, 1e-3]]), "platform_inertia"),
        (dict(platform_inertia=np.diag([1e-3, 1e-3, 5e-3])), "platform_inertia"),  # triangle inequality
        (dict(payload_inertia=np.diag([-1e-3, 1e-3, 1e-3])), "payload_inertia"),
        (dict(rail_points=np.zeros((5, 3))), "rail_points"),
        (dict(platform_joints=np.zeros((6, 2))), "platform_joints"),
        (dict(platform_inertia=np.eye(2)), "platform_inertia"),
        (dict(payload_com=[0.0, 0.1]), "payload_com"),
        (dict(home_pose=[0.0, 0.42, 0.0]), "home_pose"),
        (dict(rail_axis=[0.0, 2.0, 0.0]), "rail_axis"),
        (dict(rail_axis=[0.0, 1.0]), "rail_axis"),
        (dict(gravity=[0.0, np.nan, 0.0]), "gravity"),
        (dict(stroke_min=0.2, stroke_max=0.1), "stroke"),
    ],
)
def test_invalid_parameters_raise_parameter_error_naming_them(params, changes, name):
    """Each invalid parameter raises ParameterError (a ValueError) whose message names it."""
    with pytest.raises(ParameterError, match=name) as info:
        params.replace(**changes)
    assert isinstance(info.value, ValueError)


def test_replace_rejects_unknown_field(params):
    """replace() with a field that does not exist names it."""
    with pytest.raises(ParameterError, match="link_lenght"):
        params.replace(link_lenght=0.3)


def test_legs_that_cannot_reach_home_are_named(params):
    """A link too short for the home pose is rejected, naming the legs that cannot reach."""
    with pytest.raises(ParameterError, match=re.escape("leg(s) 1, 2, 3, 4, 5, 6 cannot reach")):
        params.replace(link_length=0.05)
    # Move only rail 4 away horizontally by 0.3 m: only leg 4 is named.
    rails = params.rail_points.copy()
    rails[3] += [0.3, 0.0, 0.0]
    with pytest.raises(ParameterError, match=r"leg\(s\) 4 cannot reach"):
        params.replace(rail_points=rails)


def test_parameters_are_immutable(params):
    """The parameter arrays are read-only, so a Mechanism's geometry cannot change behind it."""
    with pytest.raises(ValueError):
        params.rail_points[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.platform_mass = 2.0
