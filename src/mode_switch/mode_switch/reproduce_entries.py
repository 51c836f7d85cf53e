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
    Entry('table-d2', 'Paper D, D.4, Table D.2', _lazy('run_table_d2'),
          'Paper D runs 0.03 m/s / 3500 N and 0.07 m/s / 7000 N: SSE, ISE, MSE (D.17)'),
    Entry('fig-e8-e9', 'Paper E, E.4.1, Figs. E.6-E.9', _lazy('run_fig_e8_e9'),
          'E.4.1 hard stop over 20 noise seeds: switches, errors mean and std'),
    Entry('fig-e10-e13', 'Paper E, E.4.2, Figs. E.10-E.13', _lazy('run_fig_e10_e13'),
          'E.4.2 dynamic environment over 20 noise seeds: switches, errors mean and std'),
    Entry('ff-limit-cycle', 'Ch. 3.1, Paper E (E.22)', _lazy('run_ff_limit_cycle'),
          'E.4.1 without the feed-forward term: the force -> position switch'),
]
