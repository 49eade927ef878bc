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
