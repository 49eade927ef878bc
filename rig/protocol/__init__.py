"""Wire protocols of the rig bridge: frame codecs with no I/O."""
