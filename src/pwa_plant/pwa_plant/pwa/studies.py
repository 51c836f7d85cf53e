"""Reproduce entries of the PWA core (issue 3): Figs. 1.5, 1.6, 2.9."""

from __future__ import annotations

from pwa_plant.reproduce_api import Entry

__all__ = ['ENTRIES']

ENTRIES: list[Entry] = []
