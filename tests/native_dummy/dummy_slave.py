"""Pus6Integrator: the variables of a small test model for pus6's native FMI layer.

A two-axis integrator ``x' = gain * u`` with a direct-feedthrough output ``y = x + u``, an
Integer parameter and a bound that makes a step fail with fmi2Discard. Only the variables
are defined here (the native build derives modelDescription.xml from them); the behaviour
is ``model_dummy.c``. It exercises every part of the layer without the pus6 physics.
"""

from __future__ import annotations

import numpy as np
from common import Pus6Slave
from pythonfmu import Fmi2Causality, Fmi2Variability


class Pus6Integrator(Pus6Slave):
    """Two integrators ``x' = gain u`` with ``|x| <= limit`` and output ``y = x + u``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.description = "two-axis integrator: test model of pus6's native FMI 2.0 layer"
        P, I, O = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
        fixed, continuous = Fmi2Variability.fixed, Fmi2Variability.continuous
        self.declare("gain", 2.0, P, fixed, "1", "integrator gain")
        self.declare("x0", np.array([0.5, -0.25]), P, fixed, "m", "initial state")
        self.declare("limit", 10.0, P, fixed, "m", "a step that would leave |x| <= limit is discarded")
        self.declare_integer("sign", 1, "+1 or -1: sign of the integration (other values are rejected)", (-1, 1))
        self.declare("u", np.zeros(2), I, continuous, "m/s", "rate input")
        self.declare("x", np.zeros(2), O, continuous, "m", "integrator state")
        self.declare("y", np.zeros(2), O, continuous, "m", "x + u (direct feedthrough)", depends_on=("u",))
