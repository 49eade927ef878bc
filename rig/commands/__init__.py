"""Subcommands of the ``rig`` command line, one module each."""
