"""pus6._jit.borrowed: views without reference counts that see and change the very arrays they came from."""

import numpy as np

from pus6._jit import borrowed, njit
from pus6.model.kinematics import _largest_magnitude


@njit
def _write_through(values):
    matrix, (vector, factor), flag = borrowed(values)
    matrix[1, 2] = factor * vector[0]
    vector[1] = matrix[0, 0] + (1.0 if flag else 0.0)
    return matrix.shape[0] * 10 + matrix.shape[1], vector.size


def test_a_borrowed_view_reads_and_writes_the_array_it_came_from():
    matrix, vector = np.arange(12.0).reshape(3, 4), np.array([2.0, 0.0, 5.0])
    shape, size = _write_through((matrix, (vector, 3.0), True))
    assert (shape, size) == (34, 3)
    assert matrix[1, 2] == 6.0 and vector[1] == 1.0  # written through both views, nested tuples included
    assert vector[2] == 5.0 and matrix[2, 3] == 11.0  # nothing else changed


@njit
def _strided_sum(matrix):
    view = borrowed(matrix[:, ::2])
    return view.sum(), view.strides[1]


def test_a_borrowed_view_keeps_the_strides_of_a_non_contiguous_view():
    matrix = np.arange(20.0).reshape(4, 5)
    total, stride = _strided_sum(matrix)
    assert total == matrix[:, ::2].sum() and stride == 16


def test_largest_magnitude_is_numpys_max_of_abs_and_nan_where_an_entry_is():
    rng = np.random.default_rng(3)
    for _ in range(200):
        v = rng.normal(0.0, 1.0, 6)
        assert _largest_magnitude(v) == np.max(np.abs(v))
    for k in range(6):
        v = rng.normal(0.0, 1.0, 6)
        v[k] = np.nan
        assert np.isnan(_largest_magnitude(v))
        v[k] = -np.inf
        assert _largest_magnitude(v) == np.inf


def test_with_numba_off_borrowed_is_the_value_itself():
    import os
    import subprocess
    import sys

    code = ("import numpy as np; from pus6._jit import borrowed; a = np.ones(3); t = (a, (a, 2.0));"
            "assert borrowed(a) is a and borrowed(t) is t; print('ok')")
    done = subprocess.run([sys.executable, "-c", code], env={**os.environ, "NUMBA_DISABLE_JIT": "1"},
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
