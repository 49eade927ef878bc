"""Control layer of the SAS rig project: the fixed-rate loop, schedules, compensation and safety.

Note: this package's import name, ``control``, is also python-control's. Do not install both into one
environment; ``tests/test_packaging.py`` fails loudly if ``import control`` finds the other one.
"""

import models  # noqa: F401 - first: it points numba's cache at the user's folder before a kernel here is defined

#: Marker that tells this package from python-control (which has no such attribute).
SAS_RIG_PACKAGE = "sas-rig"
