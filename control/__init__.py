"""Control layer of the SAS rig project: the fixed-rate loop, schedules, compensation and safety.

Note: this package's import name, ``control``, is also python-control's. Do not install both into one
environment; ``tests/test_packaging.py`` fails loudly if ``import control`` finds the other one.
"""

#: Marker that tells this package from python-control (which has no such attribute).
SAS_RIG_PACKAGE = "sas-rig"
