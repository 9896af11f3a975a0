"""Exception types of pus6, defined in one place.

Every error pus6 raises on purpose derives from :class:`Pus6Error`, so a caller can
catch all of them at once. Errors about bad arguments also derive from
:class:`ValueError`, the Python convention for a value of the right type that is wrong.
"""

from __future__ import annotations

__all__ = [
    "Pus6Error",
    "ParameterError",
    "InputError",
    "UnreachablePoseError",
    "SingularConfigurationError",
    "ConvergenceError",
    "ScenarioError",
    "OutputWriteError",
    "NearSingularWarning",
    "ScenarioWarning",
    "StaleLockWarning",
    "UnverifiedResultsWarning",
]


class Pus6Error(Exception):
    """Base class of every error raised by pus6."""


class ParameterError(Pus6Error, ValueError):
    """Invalid mechanism or controller parameter (negative mass, non-SPD inertia, bad shape...)."""


class InputError(Pus6Error, ValueError):
    """An argument is NaN/inf or has the wrong shape; the message names the argument."""


class UnreachablePoseError(Pus6Error, ValueError):
    """A pose that at least one leg cannot reach.

    Attributes
    ----------
    pose : numpy.ndarray
        The requested pose ``[px, py, pz, alpha, beta, gamma]`` (m, rad).
    legs : tuple of int
        1-based numbers of the legs that cannot reach it.
    """

    def __init__(self, message: str, pose, legs) -> None:
        super().__init__(message)
        self.pose = pose
        self.legs = tuple(int(i) for i in legs)


class SingularConfigurationError(Pus6Error, ValueError):
    """A configuration where the Jacobian or the Euler-rate map loses rank.

    Attributes
    ----------
    pose : numpy.ndarray
        The pose at which the singularity was detected (m, rad).
    reason : str
        What is singular (``"euler"``, ``"leg"``, ``"jacobian"``, ``"mass"``, or ``"condition"``:
        the condition number beyond its limit, :mod:`pus6.model.conditioning`).
    condition : float or None
        The condition number ``kappa`` (-) when ``reason == "condition"``.
    """

    def __init__(self, message: str, pose, reason: str, condition: float | None = None) -> None:
        super().__init__(message)
        self.pose = pose
        self.reason = reason
        self.condition = condition


class ConvergenceError(Pus6Error, RuntimeError):
    """An iterative solver (forward kinematics) did not converge."""


class ScenarioError(Pus6Error, ValueError):
    """A malformed scenario or trajectory file; the message names the file, key and problem."""


class OutputWriteError(Pus6Error, OSError):
    """Writing an output file failed (a full disk, a lost mount, no permission): the message names
    the file and the free space of its file system; ``errno`` is the operating system's."""


class NearSingularWarning(UserWarning):
    """A pose beyond the warning threshold of the condition number (:mod:`pus6.model.conditioning`):
    the results are still computed, but the actuator forces may be large."""


class ScenarioWarning(UserWarning):
    """A scenario that runs but not as its author may think (a payload the default force limit
    cannot hold, :mod:`pus6.scenario.model`); the message names the file, the key and what to give."""


class StaleLockWarning(UserWarning):
    """An output folder's lock left by a process that no longer runs (or an unreadable one) was
    replaced (:func:`pus6.results.folder_lock.locked_folder`)."""


class UnverifiedResultsWarning(UserWarning):
    """A results folder was read without checking its files: its ``metrics.json`` has no record
    of them (written before pus6 kept one, :mod:`pus6.results.file_record`)."""
