"""Application layer: the ``rig`` command line, backends and drivers, recording and viewing."""

__version__ = "0.1.0"
