"""Workspace layout facts every package must satisfy (run from the repository root)."""

import configparser
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ['pwa_runtime', 'pwa_plant', 'pwa_controller', 'mode_switch', 'diode_circuit',
            'pwa_bringup']


def test_colcon_lists_every_package_as_ament_python():
    out = subprocess.run(['colcon', 'list', '--base-paths', str(ROOT / 'src')],
                         capture_output=True, text=True, check=True).stdout
    rows = {line.split()[0]: line.split()[2] for line in out.splitlines() if line.strip()}
    assert rows == {p: '(ros.ament_python)' for p in PACKAGES}


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_layout(pkg):
    base = ROOT / 'src' / pkg
    xml = ET.parse(base / 'package.xml').getroot()
    assert xml.get('format') == '3'
    assert xml.findtext('name') == pkg
    assert xml.find('export/build_type').text == 'ament_python'
    assert (base / 'resource' / pkg).is_file()
    cfg = configparser.ConfigParser()
    cfg.read(base / 'setup.cfg')
    assert cfg['install']['install_scripts'] == f'$base/lib/{pkg}'
    assert list((base / 'test').glob('test_*.py')), f'{pkg} has no tests'


@pytest.mark.parametrize('pkg', PACKAGES)
def test_installed_executables_are_in_lib_package(pkg):
    prefix = os.environ.get('COLCON_PREFIX_PATH', str(ROOT / 'install')).split(':')[0]
    setup_py = (ROOT / 'src' / pkg / 'setup.py').read_text()
    names = [line.split('=')[0].strip().strip("'\"")
             for line in setup_py.splitlines() if '= ' in line and ':main' in line]
    for name in names:
        exe = Path(prefix) / pkg / 'lib' / pkg / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe


def test_ci_runs_exactly_the_readme_test_command():
    ci = (ROOT / '.ci' / 'run').read_text()
    assert 'scripts/ws.sh test' in ci
    assert 'scripts/ws.sh test' in (ROOT / 'README.md').read_text()


def test_runtime_package_imports_no_rig_package():
    # the lockstep runtime is generic: it may import the standard library, numpy, ROS and
    # itself, never a rig, controller or thesis package
    import ast

    allowed = {'numpy', 'yaml', 'rclpy', 'std_msgs', 'rosgraph_msgs', 'rcl_interfaces',
               'pwa_runtime'}
    src = ROOT / 'src' / 'pwa_runtime' / 'pwa_runtime'
    bad = []
    for f in sorted(src.glob('*.py')):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                mods = [node.module]
            else:
                continue
            for m in mods:
                top = m.split('.')[0]
                if top not in allowed and top not in sys.stdlib_module_names:
                    bad.append((f.name, m))
    assert bad == []
