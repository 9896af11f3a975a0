"""Decimation for display only (plots and trails); metrics always use every sample.

* :func:`envelope` – peak-preserving: per bucket of consecutive samples, each series keeps its
  minimum and its maximum (in the order they occur), so no peak is lost in a plot.
* :func:`evenly_spaced` – indices of about ``count`` samples spread evenly, first and last
  included, for smooth curves such as trails.
"""

from __future__ import annotations

import numpy as np

__all__ = ["envelope", "evenly_spaced"]


def envelope(time: np.ndarray, values: np.ndarray, buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """Peak-preserving decimation of series sharing one time axis.

    Parameters
    ----------
    time : numpy.ndarray, shape (N,)
        Sample times (s), increasing.
    values : numpy.ndarray, shape (N, k)
        ``k`` series.
    buckets : int
        Number of buckets; the result has ``2 * buckets`` points (or the input unchanged when
        it has no more points than that).

    Returns
    -------
    time, values : numpy.ndarray, shapes (M,) and (M, k)
        Per bucket, the times of its first and last sample, and for each series its minimum
        and maximum over the bucket, ordered as they occur.
    """
    n = time.shape[0]
    if n <= 2 * buckets:
        return time, values
    size = -(-n // buckets)  # ceil: samples per bucket
    full = n // size  # buckets of samples only: a view of ``values`` when it is contiguous (no copy)
    rest = values[full * size :]  # the last buckets, padded with the last sample
    padded = np.concatenate([rest, np.repeat(values[-1:], (buckets - full) * size - len(rest), axis=0)])
    k = values.shape[1]
    pairs = np.concatenate(
        [_extremes(values[: full * size].reshape(full, size, k)), _extremes(padded.reshape(-1, size, k))]
    )
    starts = np.arange(buckets) * size
    times = np.stack([time[np.minimum(starts, n - 1)], time[np.minimum(starts + size - 1, n - 1)]], axis=1)
    return times.reshape(-1), pairs.reshape(2 * buckets, k)


def _extremes(blocks: np.ndarray) -> np.ndarray:
    """Per block (B, size, k) and series, its minimum and maximum in the order they occur, (B, 2, k)."""
    low, high = blocks.argmin(axis=1), blocks.argmax(axis=1)
    first, second = np.minimum(low, high), np.maximum(low, high)
    columns = np.arange(blocks.shape[2])
    rows = np.arange(blocks.shape[0])[:, None]
    return np.stack([blocks[rows, first, columns], blocks[rows, second, columns]], axis=1)


def evenly_spaced(n: int, count: int) -> np.ndarray:
    """Indices of about ``count`` of ``n`` samples, evenly spread, first and last included."""
    if n <= count:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, count).round().astype(int))
