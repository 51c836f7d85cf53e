"""Pacing to the wall clock and the lateness record (pwa_runtime.pacing), no ROS."""

from __future__ import annotations

import numpy as np
import pytest

from pwa_runtime.pacing import Pacer


def test_due_times_follow_the_factor():
    p = Pacer(5e-4, 0.5, 10)     # half real time: 1 ms per step
    p.start(100.0)
    np.testing.assert_allclose([p.due(k) for k in range(3)], [100.0, 100.001, 100.002],
                               rtol=0, atol=1e-12)


def test_inputs_early_wait_and_late_inputs_count_as_misses():
    p = Pacer(1e-3, 1.0, 5)
    p.start(0.0)
    p.published(0, 0.0)
    assert p.ready(1, 0.0004) is False and p.misses == 0    # early: wait for the due time
    p.published(1, 0.0010)
    assert p.ready(2, 0.0025) is True and p.misses == 1     # came 0.5 ms after its due time
    p.published(2, 0.0025)
    assert p.ready(3, 0.003) is True and p.misses == 1      # exactly due: no miss
    p.published(3, 0.00301)
    s = p.summary()
    assert s['steps'] == 4 and s['misses'] == 1 and s['period_us'] == pytest.approx(1000.0)
    assert s['worst_us'] == pytest.approx(500.0)
    assert s['median_us'] == pytest.approx(5.0)             # median of 0, 0, 10, 500 us
    assert s['p99_us'] == pytest.approx(np.percentile([0, 0, 10, 500], 99))


@pytest.mark.parametrize('args', [(0.0, 1.0, 3), (1e-3, 0.0, 3), (1e-3, 1.0, 0),
                                  (1e-3, float('nan'), 3)])
def test_bad_settings_are_refused(args):
    with pytest.raises(ValueError, match='Pacer'):
        Pacer(*args)
