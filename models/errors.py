"""The project's exception hierarchy.

Every error the project raises on purpose derives from :class:`RigError` and also from the matching
built-in, so callers can catch either ``RigError`` or, say, ``ValueError``. It lives in the lowest layer
so that ``control`` and ``rig`` can raise and catch the same classes.
"""

from __future__ import annotations


class RigError(Exception):
    """Base class of every error the project raises on purpose."""

    #: Exit code the CLI returns for this class of error (2 is argparse's usage error).
    exit_code = 1


class ParameterError(RigError, ValueError):
    """A model parameter or setting is outside its valid range."""

    exit_code = 3


class InputDataError(RigError, ValueError):
    """Input arrays or files are malformed (wrong shape, NaN, non-monotonic time, ...)."""

    exit_code = 4


class SimulationError(RigError, ArithmeticError):
    """A simulation diverged (NaN or infinite state)."""

    exit_code = 5


class StiffnessError(SimulationError):
    """A model is too stiff for the integrator's step budget on an input (the numbers are in the message)."""

    exit_code = 5

    def __init__(self, message: str, *, time_s: float = float("nan"), rate_per_s: float = float("nan"),
                 substeps: float = float("nan"), cap: int = 0):
        super().__init__(message)
        self.time_s, self.rate_per_s, self.substeps, self.cap = time_s, rate_per_s, substeps, cap


class FitError(SimulationError):
    """A fit's result is unusable: its simulation diverges on a test, or it ended worse than its start."""

    exit_code = 13


class WorkerError(RigError, ChildProcessError):
    """A worker process of a parallel fit or diagnosis died (a signal, the out-of-memory killer) before it
    returned its job's result; the run stops instead of waiting for a result that will never come."""

    exit_code = 14
