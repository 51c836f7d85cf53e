"""docs/tutorial.md: every `pwa` command of its sh blocks, run exactly as written."""

import re
import runpy
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest

from pwa_plant.pwa.cli import main
from pwa_plant.pwa.modelfile import load_model

ROOT = Path(__file__).resolve().parents[3]
TUTORIAL = ROOT / 'docs' / 'tutorial.md'


def commands():
    text = TUTORIAL.read_text()
    out = []
    for block in re.findall(r'```sh\n(.*?)```', text, flags=re.S):
        for line in block.strip().splitlines():
            m = re.search(r'#\s*exit (\d+)\s*$', line)
            code = int(m.group(1)) if m else 0
            out.append((line.split('#')[0].strip(), code))
    return out


def test_the_pwa_entry_point_is_declared():
    setup = (ROOT / 'src' / 'pwa_plant' / 'setup.py').read_text()
    assert "'pwa = pwa_plant.pwa.cli:main'," in setup


@pytest.mark.skipif(not TUTORIAL.is_file(), reason='docs/ not in this tree')
def test_tutorial_commands_run_as_written(tmp_path, monkeypatch, capsys):
    shutil.copytree(ROOT / 'examples', tmp_path / 'examples')
    monkeypatch.chdir(tmp_path)
    cmds = commands()
    assert len(cmds) >= 6 and sum(c.startswith('pwa ') for c, _ in cmds) >= 6
    outputs = {}
    for cmd, code in cmds:
        argv = shlex.split(cmd)
        if argv[:2] == ['mkdir', '-p']:
            Path(argv[2]).mkdir(parents=True, exist_ok=True)
            continue
        capsys.readouterr()
        if argv[0] == 'python':
            # an example script with a main(argv) (it needs pwa_controller, as verify does)
            pytest.importorskip('pwa_controller.design.placement')
            mod = runpy.run_path(argv[1])
            assert mod['main'](argv[2:]) == code, cmd
            outputs[argv[1], code] = capsys.readouterr().out
            continue
        assert argv[0] == 'pwa', f'the tutorial test runs mkdir, pwa and python: {cmd}'
        verb = argv[1]
        while (verb, code) in outputs:      # the second run of a verb: 'check2', ...
            verb += '2'
        assert main(argv[1:]) == code, cmd
        outputs[verb, code] = capsys.readouterr().out
    # the numbers the text quotes
    cut = outputs['cut', 0]
    assert re.search(r'gravity\s+18\s+0\.01\s', cut) and re.search(r'coulomb\s+8\s+0\.05', cut)
    assert 'cells of the system: 432' in cut
    m = load_model('out/tutorial/pendulum.yaml')
    assert len(m.system.cells) == 432
    assert 'equilibria at tau = 0: 3' in outputs['info', 0]
    assert 'partition: ok' in outputs['check', 0]
    sw = outputs['simulate', 0]
    err = float(re.search(r'solve_ivp\): theta (\S+) rad', sw).group(1))
    assert 0.005 < err < 0.1
    data = np.loadtxt('out/tutorial/swing.csv', delimiter=',', skiprows=1)
    assert data.shape == (5001, 5) and abs(data[-1, 0] - 5.0) < 1e-9
    assert Path('out/tutorial/swing.png').stat().st_size > 10000
    over = outputs['simulate', 2]
    assert 'outcome: left_domain' in over
    t = float(re.search(r'left_domain at t = (\S+) s', over).group(1))
    assert abs(t - 0.385) < 1e-3
    assert 'feasible' in outputs['verify', 0]
    # section 6: the designed loop
    design = outputs['examples/pendulum/design.py', 0]
    assert 'closed loop: 144 cells' in design and 'achieved poles -6+0j, -5+0j, -4+0j' in design
    assert 'partition: ok' in outputs['check2', 0]
    jump = float(re.search(r'largest jump of the vector field (\S+)', outputs['check2', 0])[1])
    assert jump < 1e-12
    loop = outputs['simulate2', 0]
    assert 'outcome: ok' in loop
    assert abs(float(re.search(r'final theta = (\S+) rad', loop)[1]) - 0.3) < 1e-3
    ver = outputs['verify2', 0]
    assert 'equilibrium theta = 0.3, omega = 0, e = -0.185' in ver
    assert ': feasible' in ver
