"""Identification: output-error fits of the SAS plant and damper elements, and the diagnosis of what a
fitted model still misses (candidate mechanisms fitted nested on the baseline, chosen on held-out data)."""
