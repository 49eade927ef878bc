"""Rerun views of runs: the dashboard layout, the live feed process, and replay of logs."""
