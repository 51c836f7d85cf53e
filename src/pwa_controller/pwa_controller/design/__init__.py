"""Gain design and stability analysis (issue 6)."""
