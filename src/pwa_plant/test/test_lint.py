"""ruff over this package inside `colcon test` (as ament_flake8 runs in ROS packages)."""

from pathlib import Path

from pwa_runtime.lint_testing import ruff_errors


def test_ruff():
    assert ruff_errors(Path(__file__).resolve().parents[1]) == []
