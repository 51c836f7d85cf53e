"""Reproduce entries of the hydraulic models (issue 4): Paper C figures and tables."""

from __future__ import annotations

from pwa_plant.reproduce_api import Entry

__all__ = ['ENTRIES']

ENTRIES: list[Entry] = []
