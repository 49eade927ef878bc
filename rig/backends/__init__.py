"""Backends the control loop can drive: ``sim`` (the simulated plant), ``serial`` and ``can`` (a rig bridge)."""
