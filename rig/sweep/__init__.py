"""``rig sweep``: studies over many simulations (laws x gains x excitations x uncertain plants), described in a
TOML file and run serially or on Dask distributed.

spec (the file, checked) -> plan (one row per simulation) -> tasks (chunks of rows, each a pure function of
its rows) -> table (one row per simulation, Parquet or CSV) and one figure per metric.
"""
