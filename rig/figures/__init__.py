"""Matplotlib figures (PNG, headless Agg backend)."""
