"""ruff as a test of every package, so `colcon test` lints as ament_flake8 does in ROS packages.

Each package's ``test/test_lint.py`` calls :func:`ruff_errors` on its own directory. ruff reads
the workspace's one ``ruff.toml`` (found above the package; line length 99 as ament_flake8).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

__all__ = ['find_ruff_config', 'ruff_errors']


def find_ruff_config(start: Path) -> Path:
    """The nearest ``ruff.toml`` at or above ``start``; a clear error if there is none."""
    for d in [start, *start.parents]:
        cfg = d / 'ruff.toml'
        if cfg.is_file():
            return cfg
    raise FileNotFoundError(f'no ruff.toml at or above {start}: the workspace lint configuration '
                            'is the ruff.toml of the repository root')


def ruff_errors(package_dir: Path, config: Path | None = None) -> list[str]:
    """ruff's findings for ``package_dir``, one ``path:line:col: CODE message`` per entry.

    Runs the ruff of this interpreter (``python -m ruff``, pinned in requirements.txt); raises
    RuntimeError when ruff cannot run at all (not installed, bad configuration), so a missing
    linter fails the test instead of passing it.
    """
    package_dir = Path(package_dir).resolve()
    cfg = Path(config) if config is not None else find_ruff_config(package_dir)
    cmd = [sys.executable, '-m', 'ruff', 'check', '--no-cache', '--output-format', 'concise',
           '--config', str(cfg), str(package_dir)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cfg.parent)
    if proc.returncode not in (0, 1):
        raise RuntimeError(f'ruff could not run (exit {proc.returncode}): '
                           f'{(proc.stderr or proc.stdout).strip()}')
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    return [ln for ln in lines if ':' in ln and not ln.startswith(('Found ', '[*]'))]
