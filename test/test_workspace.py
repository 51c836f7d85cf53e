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


def _imports(files):
    """``(file name, absolute module name)`` of every import in ``files``, function-level too.

    Relative imports are resolved against the file's package (``from ..thesis import x`` in
    ``pwa_plant/pwa/cli.py`` is ``pwa_plant.thesis``), so they cannot hide an upward import.
    """
    import ast

    out = []
    for f in sorted(files):
        pkg = '.'.join(f.relative_to(ROOT / 'src').parts[1:-1])   # src/<dist>/<pkg...>/f
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                out += [(f.name, a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split('.')[:len(pkg.split('.')) - node.level + 1]
                    mod = '.'.join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module
                out.append((f.name, mod))
    return out


def _outside(imports, allowed):
    """The imports whose module is neither stdlib nor under one of the ``allowed`` prefixes."""
    return [(f, m) for f, m in imports
            if m.split('.')[0] not in sys.stdlib_module_names
            and not any(m == a or m.startswith(a + '.') for a in allowed)]


def test_runtime_package_imports_no_rig_package():
    # the lockstep runtime is generic: it may import the standard library, numpy, ROS and
    # itself, never a rig, controller or thesis package
    allowed = {'numpy', 'yaml', 'rclpy', 'std_msgs', 'rosgraph_msgs', 'rcl_interfaces',
               'pwa_runtime'}
    src = ROOT / 'src' / 'pwa_runtime' / 'pwa_runtime'
    assert _outside(_imports(src.glob('*.py')), allowed) == []


def test_imports_resolve_relative_ones():
    # the checks below rely on this: a relative import that leaves pwa/ is seen as such
    f = ROOT / 'src' / 'pwa_plant' / 'pwa_plant' / 'thesis' / 'studies.py'
    mods = {m for _, m in _imports([f])}
    assert {'pwa_plant.thesis.examples', 'pwa_plant.pwa.simulate', 'numpy'} <= mods
    assert _outside([('x.py', 'pwa_plant.thesis.examples'), ('x.py', 'numpy.linalg'),
                     ('x.py', 'json')], {'numpy', 'pwa_plant.pwa'}) == [
        ('x.py', 'pwa_plant.thesis.examples')]


#: What the PWA core may import (issue 13, Architecture: the thesis studies, examples and
#: plots leave the numpy/scipy-only core). The ``pwa`` command is the one exception: its
#: verbs import matplotlib (``simulate --plot``) and the LMI code (``verify``) when run.
PWA_CORE_ALLOWED = {'numpy', 'scipy', 'yaml', 'pwa_plant.pwa'}
PWA_CLI_RUNTIME_IMPORTS = {('cli.py', 'matplotlib'), ('cli.py', 'matplotlib.pyplot'),
                           ('cli.py', 'pwa_controller.design.lmi')}


def test_pwa_core_imports_only_numpy_scipy_and_itself():
    src = ROOT / 'src' / 'pwa_plant' / 'pwa_plant' / 'pwa'
    bad = set(_outside(_imports(src.glob('*.py')), PWA_CORE_ALLOWED))
    assert bad == PWA_CLI_RUNTIME_IMPORTS


def _loaded_after_import(modules):
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(
        [str(ROOT / 'src' / p) for p in PACKAGES] + [os.environ.get('PYTHONPATH', '')])}
    code = ('import sys\n'
            + ''.join(f'import {m}\n' for m in modules)
            + 'print("\\n".join(sorted(sys.modules)))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         env=env, check=True).stdout
    return set(out.split())


def test_importing_the_pwa_core_loads_no_plotting_ros_or_thesis_code():
    src = ROOT / 'src' / 'pwa_plant' / 'pwa_plant' / 'pwa'
    modules = ['pwa_plant.pwa'] + [f'pwa_plant.pwa.{f.stem}' for f in sorted(src.glob('*.py'))
                                   if f.stem != '__init__']
    loaded = _loaded_after_import(modules)
    assert set(modules) <= loaded
    tops = {m.split('.')[0] for m in loaded}
    assert tops & {'matplotlib', 'rclpy', 'cvxpy', 'pwa_controller', 'diode_circuit',
                   'mode_switch', 'pwa_bringup'} == set()
    assert {m for m in loaded if m.startswith(('pwa_plant.thesis', 'pwa_plant.hydraulics'))
            or m == 'pwa_plant.reproduce_api'} == set()


#: The generic design modules (issue 13, Architecture: ``models``, ``placement`` and ``lmi``
#: split generic from hydraulic): they take plain matrices or a ``PWASystem`` and may import
#: the numerical libraries, the PWA core and each other, never the hydraulic designs
#: (``hydraulic_*``, ``paper_d``, ``paper_e``, ...), a rig, the gain presets or the thesis.
DESIGN_GENERIC = ('models', 'placement', 'lmi', 'analysis')
DESIGN_GENERIC_ALLOWED = {'numpy', 'scipy', 'control', 'cvxpy', 'matplotlib', 'pwa_plant.pwa',
                          *(f'pwa_controller.design.{m}' for m in DESIGN_GENERIC)}


def test_generic_design_modules_import_no_hydraulic_module():
    src = ROOT / 'src' / 'pwa_controller' / 'pwa_controller' / 'design'
    files = [src / f'{m}.py' for m in DESIGN_GENERIC]
    imports = _imports(files)
    assert {f for f, _ in imports} == {f.name for f in files}   # every module was read
    assert _outside(imports, DESIGN_GENERIC_ALLOWED) == []
    loaded = _loaded_after_import([f'pwa_controller.design.{m}' for m in DESIGN_GENERIC])
    hydraulic = {m for m in loaded if m.startswith(('pwa_plant.hydraulics', 'pwa_plant.thesis',
                                                    'pwa_controller.design.hydraulic',
                                                    'pwa_controller.design.paper',
                                                    'pwa_controller.gains'))}
    assert hydraulic == set()


# --- package manifests, rosdep keys and pins (issue 14) ---

def _package_xmls():
    return {p: ROOT / 'src' / p / 'package.xml' for p in PACKAGES}


@pytest.fixture(scope='module')
def format3_schema():
    import xmlschema

    return xmlschema.XMLSchema(str(ROOT / 'docs' / 'schema' / 'package_format3.xsd'))


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_matches_format3_schema(pkg, format3_schema):
    errors = [f'{e.path}: {e.reason}' for e in format3_schema.iter_errors(
        str(_package_xmls()[pkg]))]
    assert errors == []


def test_format3_schema_rejects_broken_manifests(format3_schema):
    # the schema test can fail: each edit below breaks one REP 149 rule
    good = _package_xmls()['pwa_runtime'].read_text()
    assert format3_schema.is_valid(good)
    broken = {
        'format 2': good.replace('format="3"', 'format="2"'),
        'two-part version': good.replace('<version>0.1.0</version>', '<version>0.1</version>'),
        'no maintainer e-mail': good.replace(' email="maintainers@pwa-hybrid.org"', ''),
        'upper-case name': good.replace('<name>pwa_runtime</name>', '<name>PWA_runtime</name>'),
        'dependency before license': good.replace(
            '<license>', '<exec_depend>rclpy</exec_depend>\n  <license>', 1),
        'unknown element': good.replace('<export>', '<run_depend>x</run_depend>\n  <export>'),
    }
    assert {k for k, xml in broken.items() if format3_schema.is_valid(xml)} == set()


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_parses_cleanly_with_catkin_pkg(pkg):
    # catkin_pkg is the parser rosdep, colcon-ros and bloom read package.xml with
    from catkin_pkg.package import parse_package

    warnings = []
    manifest = parse_package(str(_package_xmls()[pkg]), warnings=warnings)
    manifest.validate(warnings=warnings)
    assert (manifest.name, manifest.package_format, warnings) == (pkg, 3, [])


def _rosdep_list():
    import yaml

    return yaml.safe_load((ROOT / 'docs' / 'rosdep_keys.yaml').read_text())


def _dependencies():
    tags = ('depend', 'build_depend', 'build_export_depend', 'buildtool_depend',
            'buildtool_export_depend', 'exec_depend', 'test_depend', 'doc_depend')
    deps = {}
    for pkg, path in _package_xmls().items():
        root = ET.parse(path).getroot()
        for tag in tags:
            for el in root.findall(tag):
                deps.setdefault(el.text.strip(), set()).add(pkg)
    return deps


def test_every_package_dependency_is_known():
    known = _rosdep_list()
    deps = _dependencies()
    unknown = {d: sorted(p) for d, p in deps.items()
               if d not in PACKAGES and d not in known['ros_packages']
               and d not in known['rosdep_keys']}
    assert unknown == {}, f'dependencies neither a workspace package, a ROS package nor a ' \
                          f'rosdep key of docs/rosdep_keys.yaml: {unknown}'
    stale = sorted(set(known["ros_packages"]) | set(known["rosdep_keys"]))
    assert [k for k in stale if k not in deps] == [], 'docs/rosdep_keys.yaml lists unused names'
    assert set(known['pip_only']).isdisjoint(deps), 'a pip-only package is named in package.xml'


def _pins(name):
    pins = {}
    for line in (ROOT / name).read_text().splitlines():
        line = line.split('#')[0].strip()
        if line:
            req, _, marker = line.partition(';')
            pkg, _, version = req.partition('==')
            assert version, f'{name}: {line!r} is not pinned with =='
            pins[(pkg.strip().lower(), marker.strip())] = version.strip()
    return pins


def test_every_pip_rosdep_key_and_pip_only_package_is_pinned():
    known = _rosdep_list()
    pinned = {pkg for pkg, _ in _pins('requirements-no-ros.txt')}
    wanted = {v['pip'] for v in known['rosdep_keys'].values() if 'pip' in v}
    wanted |= set(known['pip_only'])
    assert wanted - pinned == set()


def test_requirement_files_pin_the_same_versions():
    full, no_ros = _pins('requirements.txt'), _pins('requirements-no-ros.txt')
    # the one deliberate difference: on the apt path's Python (3.12) numpy is the distro's
    # 1.26.4, which apt Jazzy's message extensions are built against
    assert no_ros.pop(('numpy', 'python_version == "3.12"')) == '1.26.4'
    no_ros[('numpy', 'python_version >= "3.11"')] = no_ros.pop(
        ('numpy', 'python_version >= "3.11" and python_version != "3.12"'))
    assert {k: v for k, v in full.items() if not k[0].startswith('ros-jazzy-')} == no_ros
    # colcon-core >= 0.20 declares setuptools < 80 (its --symlink-install needs it)
    major = int(no_ros[('setuptools', '')].split('.')[0])
    colcon = tuple(int(x) for x in no_ros[('colcon-core', '')].split('.')[:2])
    assert major < 80 and colcon >= (0, 20)


def test_readme_apt_section_has_the_checked_steps():
    text = (ROOT / 'README.md').read_text()
    assert '### On a ROS 2 Jazzy apt install' in text
    section = text.split('### On a ROS 2 Jazzy apt install', 1)[1].split('\n## ', 1)[0]
    for line in ('python3 -m venv --system-site-packages .venv', 'touch .venv/COLCON_IGNORE',
                 'rosdep install --from-paths src -i', 'pip install -r requirements-no-ros.txt',
                 'colcon build --symlink-install', 'docs/rosdep_keys.yaml'):
        assert line in section, line
    for key in _rosdep_list()['rosdep_keys']:
        if key.endswith('-pip'):
            assert f'`{key}`' in section, key
