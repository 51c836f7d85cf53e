"""docs/tutorial.md, end to end: every ``sh`` and ``bash`` block, in order, exactly as written,
in a shell in a fresh directory (a copy of examples/) with the built workspace on PATH; then
the files the tutorial promises and the numbers it quotes. The one test of the tutorial
(issue 13: "A test runs the tutorial's commands exactly as written").

Needs the workspace built (``scripts/ws.sh test`` builds it first).
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / 'docs' / 'tutorial.md'
TIMEOUT_S = 900.0      # per command: generous, the machine is shared (no timing asserted)


def tutorial_commands(text: str) -> list[tuple[str, int]]:
    """``(command, expected exit status)`` of every ``sh``/``bash`` block line, in order
    (a trailing ``# exit N`` gives the status; ``\\`` continues a line)."""
    out = []
    for block in re.findall(r'^```(?:sh|bash)\n(.*?)^```', text, flags=re.S | re.M):
        joined = re.sub(r'\\\n\s*', ' ', block)
        for line in joined.strip().splitlines():
            if not line.strip() or line.lstrip().startswith('#'):
                continue
            m = re.search(r'#\s*exit (\d+)\s*$', line)
            out.append((line[:m.start()].strip() if m else line.strip(),
                        int(m.group(1)) if m else 0))
    return out


def _workspace_env() -> dict[str, str]:
    install = ROOT / 'install'
    libs = sorted(str(d) for d in install.glob('*/lib/*') if d.is_dir())
    if not libs or not (install / 'pwa_bringup' / 'lib' / 'pwa_bringup' / 'scenario').is_file():
        pytest.fail(f'workspace not built: no executables under {install} (run '
                    'PWA_VENV=... scripts/ws.sh build)')
    env = os.environ.copy()
    env['PATH'] = os.pathsep.join([*libs, env.get('PATH', '')])
    env.pop('ROS_DOMAIN_ID', None)        # scenario takes a free domain per run
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def test_tutorial_commands_parse():
    cmds = tutorial_commands(TUTORIAL.read_text())
    first = [c.split()[0] for c, _ in cmds]
    # the whole road: cut, check, design, verify, graph, analyse, replay
    for exe in ('pwa', 'python', 'scenario', 'analyze', 'replay'):
        assert exe in first, exe
    assert first.index('pwa') < first.index('python') < first.index('scenario') \
        < first.index('analyze') < first.index('replay')
    assert ('pwa simulate out/tutorial/pendulum.yaml --x0 theta=1.0 omega=9.0 --t-end 5', 2) \
        in cmds


def test_tutorial_runs_as_written(tmp_path):
    from pwa_bringup.bagio import read_arrays
    from pwa_plant.pwa import load_model

    text = TUTORIAL.read_text()
    flat = ' '.join(text.split())          # the prose, line breaks as spaces
    env = _workspace_env()
    shutil.copytree(ROOT / 'examples', tmp_path / 'examples')
    out: dict[str, list[str]] = {}
    for cmd, code in tutorial_commands(text):
        proc = subprocess.run(['bash', '-c', cmd], cwd=tmp_path, env=env, text=True,
                              capture_output=True, timeout=TIMEOUT_S)
        log = proc.stdout + proc.stderr
        assert proc.returncode == code, f'{cmd}: exit {proc.returncode}, not {code}\n' \
                                        f'{log[-3000:]}'
        argv = shlex.split(cmd)
        out.setdefault(argv[0], []).append(log)
        if argv[0] == 'pwa':
            out.setdefault(f'pwa {argv[1]}', []).append(proc.stdout)
    t = tmp_path / 'out' / 'tutorial'

    # sections 2-5: the model file, cut, checked, simulated, verified (the numbers the text
    # quotes)
    cut, = out['pwa cut']
    assert re.search(r'gravity\s+18\s+0\.01\s', cut) and re.search(r'coulomb\s+8\s+0\.05', cut)
    assert 'cells of the system: 432' in cut and '18 x 8 x 3 = 432' in flat
    assert len(load_model(t / 'pendulum.yaml').system.cells) == 432
    assert 'equilibria at tau = 0: 3' in out['pwa info'][0]
    check, check_loop = out['pwa check']
    assert 'partition: ok' in check
    swing, over, loop = out['pwa simulate']
    err = float(re.search(r'solve_ivp\): theta (\S+) rad', swing).group(1))
    assert 0.005 < err < 0.1                       # 'a few hundredths of a radian'
    data = np.loadtxt(t / 'swing.csv', delimiter=',', skiprows=1)
    assert data.shape == (5001, 5) and abs(data[-1, 0] - 5.0) < 1e-9
    assert (t / 'swing.png').stat().st_size > 10000
    assert 'outcome: left_domain' in over
    t_over = float(re.search(r'left_domain at t = (\S+) s', over).group(1))
    assert abs(t_over - 0.385) < 1e-3 and 'after 0.385 s' in flat
    verify, verify_loop = out['pwa verify']
    assert ': feasible' in verify and 'verdict: certified' in verify
    assert '(48 of 432 cells meet it)' in verify and 'other equilibria in the box: none' in verify
    rate = re.search(r'with a = (\S+) 1/s', verify)[1]
    best = re.search(r'allows at most (\S+) 1/s', verify)[1]
    assert float(rate) == pytest.approx(float(best) / 8, rel=1e-3)
    assert f'a = {rate} 1/s' in flat and f'({best} 1/s here)' in flat

    # section 6: the designed loop, checked, simulated, verified
    assert 'partition: ok' in check_loop
    jump = float(re.search(r'largest jump of the vector field (\S+)', check_loop)[1])
    assert jump < 1e-12
    assert 'outcome: ok' in loop
    assert abs(float(re.search(r'final theta = (\S+) rad', loop)[1]) - 0.3) < 1e-3
    assert 'equilibrium theta = 0.3, omega = 0, e = -0.185' in verify_loop
    assert ': feasible' in verify_loop and 'verdict: certified' in verify_loop
    rate = re.search(r'with a = (\S+) 1/s', verify_loop)[1]
    best = re.search(r'allows at most (\S+) 1/s', verify_loop)[1]
    assert float(rate) == pytest.approx(float(best) / 32, rel=1e-3)
    assert f'decay rate a = {rate} 1/s (1/32 of the linearisation\'s {best} 1/s' in flat
    design = out['python'][0]
    assert 'closed loop: 144 cells' in design and 'achieved poles -6+0j, -5+0j, -4+0j' in design
    m = re.search(r'predicted run \(ok, 1000 steps of 0.005 s\): final theta - r = (\S+) rad, '
                  r'overshoot (\S+) %, largest \|tau\| (\S+) N m', design)
    assert m, design
    assert abs(float(m[1])) < 1e-3 and float(m[3]) < 2.0
    assert f'final error {m[1]} rad, overshoot {m[2]} %, largest torque {m[3]} N m' in flat
    assert (t / 'gains.yaml').is_file() and (t / 'loop.yaml').is_file()

    # section 7: the graph run
    run = out['scenario'][0]
    assert '1000 steps (DONE), complete True' in run
    assert '1000 steps (DONE), complete True' in flat
    facts = json.loads((t / 'bag.run' / 'run.json').read_text())
    assert facts['complete'] is True and facts['steps'] == 1000 and facts['state'] == 'DONE'
    assert all(n['exit_code'] == 0 for n in facts['nodes'].values()), facts['nodes']

    # section 8: analysis, plots, and the recorded run equals the prediction
    ana = out['analyze'][0]
    assert 'complete: True' in ana
    m = re.search(r'step of theta at t = 0 s: rise (\S+) s, settling (\S+) s, overshoot '
                  r'(\S+) %', ana)
    assert m, ana
    assert f'rise time of {m[1]} s, settling in {m[2]} s (2 %) and {m[3]} % overshoot' in flat
    for png in ('topic_measurement.png', 'topic_command.png', 'topic_run_status.png',
                'step_theta.png'):
        assert (t / 'plots' / png).stat().st_size > 10000, png
    res = json.loads((t / 'analysis.json').read_text())
    assert res['complete'] is True and res['steps'] == 1000
    meas = read_arrays(t / 'bag')['/measurement']
    pred = np.loadtxt(t / 'predicted.csv', delimiter=',', skiprows=1)
    np.testing.assert_array_equal(meas['k'], np.arange(1000))
    np.testing.assert_allclose(meas['theta'], pred[:, 1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(meas['omega'], pred[:, 2], rtol=0, atol=1e-9)
    assert abs(meas['theta'][-1] - 0.3) < 1e-3

    # section 9: replay
    assert 'replayed 1000 of 1000 steps: max |u - u_bag| = 0, 0 mismatches' in out['replay'][0]
