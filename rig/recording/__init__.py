"""Run logs: the MCAP log format, the recorder process, reading and recovering logs."""
