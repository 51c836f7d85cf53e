"""Studies of the thesis that mode_switch contributes to ``reproduce``.

See pwa_plant.reproduce_api for the contract; the study code is in mode_switch.studies.
"""

from __future__ import annotations

from pathlib import Path

from pwa_plant.reproduce_api import Entry, StudyResult

__all__ = ['ENTRIES']


def _lazy(name: str):
    def run(out_dir: Path, quick: bool) -> StudyResult:
        from . import studies
        return getattr(studies, name)(out_dir, quick)
    return run


ENTRIES: list[Entry] = [
    Entry('fig-3.6', 'Ch. 3.4, Figs. 3.3, 3.5, 3.6', _lazy('run_fig36'),
          'relay, time-delayed relay and hysteresis relay on one noisy signal: switch counts'),
]
