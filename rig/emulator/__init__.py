"""The rig emulator: the device side of the wire protocols, driven by the simulated plant."""
