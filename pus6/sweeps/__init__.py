"""Sweeps and Monte Carlo studies of closed-loop scenarios on dask.distributed (``pus6 sweep``).

* :mod:`~pus6.sweeps.spec`: the sweep file (base scenario, overrides, axes), read and checked;
* :mod:`~pus6.sweeps.keys`: dotted scenario keys (``model_error.eps_M``);
* :mod:`~pus6.sweeps.points`: axis values, the points, each point's resolved scenario and hash;
* :mod:`~pus6.sweeps.runner`: one point on a worker -> one table row (never raises);
* :mod:`~pus6.sweeps.table`: the results table (journal, Parquet, CSV);
* :mod:`~pus6.sweeps.engine`: the cluster, the futures, resume and stop;
* :mod:`~pus6.sweeps.plots`: summary figures of a table;
* :mod:`~pus6.cli.sweep`: the ``pus6 sweep`` command.

See docs/sweeps.md.
"""
