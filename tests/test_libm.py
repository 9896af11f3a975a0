"""pus6.libm gives the C library's pow, exp and log element by element, in the shape given: the
functions whose numpy form changes its last bits with the CPU (AVX-512 or not)."""

from __future__ import annotations

import math

import numpy as np

from pus6 import libm


def test_each_value_is_the_c_library_s():
    rng = np.random.default_rng(7)
    unit, wide = rng.uniform(0.0, 1.0, (50, 40)), rng.uniform(-30.0, 30.0, 2000)
    positive = np.exp(rng.uniform(-20.0, 20.0, 2000))
    np.testing.assert_array_equal(libm.power(unit, 3.0), np.vectorize(lambda v: math.pow(v, 3.0))(unit))
    np.testing.assert_array_equal(libm.exp(wide), [math.exp(v) for v in wide])
    np.testing.assert_array_equal(libm.log(positive), [math.log(v) for v in positive])
    assert libm.power(unit, 3.0).shape == (50, 40) and libm.exp(2.0).shape == ()
    assert libm.power([[2.0]], 10).tolist() == [[1024.0]]
