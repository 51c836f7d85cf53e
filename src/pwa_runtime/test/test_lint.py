"""ruff over this package inside `colcon test` (as ament_flake8 runs in ROS packages)."""

from pathlib import Path

from pwa_runtime.lint_testing import ruff_errors


def test_ruff():
    assert ruff_errors(Path(__file__).resolve().parents[1]) == []


def test_ruff_errors_reports_a_violation(tmp_path):
    # the lint test can fail: a package with an unused import and a 100-character line
    cfg = Path(__file__).resolve().parents[3] / 'ruff.toml'
    pkg = tmp_path / 'pkg'
    pkg.mkdir()
    (pkg / 'bad.py').write_text('import os\n' + 'x = "' + 'a' * 94 + '"\n')
    errors = ruff_errors(pkg, config=cfg)
    codes = {e.split()[1] for e in errors}
    assert {'E501', 'F401'} <= codes, errors


def test_line_length_is_ament_flake8s_99():
    import re

    cfg = (Path(__file__).resolve().parents[3] / 'ruff.toml').read_text()
    assert re.findall(r'^line-length\s*=\s*(\d+)', cfg, re.M) == ['99']
