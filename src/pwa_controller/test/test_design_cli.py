"""The ``design`` command and the reproduce entries of issue 6."""

from __future__ import annotations

import pytest

from pwa_controller.design.cli import main
from pwa_controller.design.studies import ENTRIES
from pwa_plant.reproduce_api import check_flat


def test_poles_command_prints_and_writes(tmp_path, capsys):
    assert main(['poles', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'bandwidth -3 dB: 21.59 Hz' in out and 'bandwidth -3 dB: 2.614 Hz' in out
    assert (tmp_path / 'design_pole_zero.png').stat().st_size > 10_000
    assert (tmp_path / 'design_bode.png').stat().st_size > 10_000


def test_poles_paper_d(capsys):
    assert main(['poles', '--model', 'paper_d', '--gains', 'paper_d']) == 0
    out = capsys.readouterr().out
    assert 'Paper D closed loop' in out and out.count('poles [rad/s]') == 2


@pytest.mark.parametrize('argv, match', [
    (['place', '--mode', 'position', '--poles=-1,-2'], '2 poles requested'),
    (['place', '--mode', 'force', '--poles', 'a,b,c,d'], 'cannot read'),
    (['poles', '--gains', 'nope'], 'unknown gain preset'),
])
def test_bad_input_is_a_message_not_a_traceback(argv, match, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith('design: error:') and match in err and 'Traceback' not in err


def test_place_command_round_trip(capsys):
    rc = main(['place', '--mode', 'position',
               '--poles=-268.94469448+1255.08888312j,-268.94469448-1255.08888312j,'
               '-58.06289136,-48.89778685'])
    out = capsys.readouterr().out
    assert rc == 0 and 'K1 = 190' in out and 'Ki = 5000' in out


def test_lmi_command_has_no_diode_case(capsys):
    with pytest.raises(SystemExit):
        main(['lmi', '--case', 'diode'])
    assert "invalid choice: 'diode'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(['lmi', '--help'])
    assert 'diode_circuit.pwa_model --lmi' in capsys.readouterr().out.replace('\n', ' ')


def test_lmi_command_switched(capsys):
    assert main(['lmi', '--case', 'switched']) == 0
    out = capsys.readouterr().out
    assert out.count('expected infeasible: ok') == 2


def test_lmi_pwa_entry_is_not_registered_here():
    assert 'lmi-pwa' not in [e.name for e in ENTRIES]


@pytest.mark.parametrize('entry', ENTRIES, ids=[e.name for e in ENTRIES])
def test_entry_quick(entry, tmp_path):
    res = entry.run(tmp_path, True)
    check_flat(entry.name, res.ours)
    for plot in res.plots:
        assert plot.startswith(entry.name) and (tmp_path / plot).is_file()
