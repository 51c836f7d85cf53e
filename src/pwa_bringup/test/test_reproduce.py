"""The reproduce command: every registered entry runs (quick mode) and its JSON is complete."""

import json

import matplotlib
import pytest

from pwa_bringup import reproduce
from pwa_plant.reproduce_api import Entry, StudyResult, check_flat

matplotlib.use('Agg')

ENTRIES = reproduce.collect_entries()


@pytest.mark.parametrize('name', sorted(ENTRIES))
def test_every_entry_runs_quick(name, tmp_path):
    rec = reproduce.run_entry(ENTRIES[name], tmp_path, quick=True)
    data = json.loads((tmp_path / f'{name}.json').read_text())
    assert data['source'] == ENTRIES[name].source
    assert set(data) >= {'source', 'ours', 'thesis', 'notes'}
    assert data['ours'] == rec['ours']
    for plot in data['plots']:
        assert (tmp_path / plot).stat().st_size > 1000, plot


def _toy(out, quick):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 2])
    fig.savefig(out / 'toy_line.png')
    plt.close(fig)
    return StudyResult(ours={'slope': 2.0, 'poles': [[-1.0, 2.0], [-1.0, -2.0]]},
                       thesis={'slope': 2.1, 'printed_only': 7}, notes='toy',
                       plots=['toy_line.png'])


def test_index_sets_ours_beside_thesis(tmp_path):
    rec = reproduce.run_entry(Entry('toy', 'Table X.1', _toy), tmp_path)
    index = reproduce.write_index([rec], {'broken': 'ValueError: x'}, tmp_path).read_text()
    assert '| slope | 2 | 2.1 |' in index
    assert '| printed_only |  | 7 |' in index
    assert 'broken' in index
    assert json.loads((tmp_path / 'toy.json').read_text())['ours']['slope'] == 2.0


@pytest.mark.parametrize('bad', [{}, {'x': float('nan')}, {'x': {'nested': 1}}, {'x': [1, 'a']}])
def test_malformed_ours_is_refused_naming_the_key(bad):
    with pytest.raises(ValueError, match='toy'):
        check_flat('toy', bad)


def test_list_and_unknown_name(capsys):
    assert reproduce.main(['--list']) == 0
    assert reproduce.main(['no-such-entry', '--out', '/tmp/x']) == 2
    assert 'unknown entries' in capsys.readouterr().err


def _toy_expected(out, quick):
    return StudyResult(ours={'n': 7000}, thesis={'ise': 1.25e9, 'mse': 178e3},
                       expected={'n': 7022}, expected_derivation={'n': 'ise / mse'})


def test_expected_values_carry_their_derivation(tmp_path):
    entry = Entry('toy2', 'Table X.2', _toy_expected, circular='fed Table X.2, read back')
    rec = reproduce.run_entry(entry, tmp_path)
    assert rec['expected'] == {'n': 7022} and rec['expected_derivation'] == {'n': 'ise / mse'}
    assert rec['circular'] == 'fed Table X.2, read back'
    index = reproduce.write_index([rec], {}, tmp_path).read_text()
    assert '| n | 7000 |  | 7022 |' in index
    assert '- expected n: ise / mse' in index
    assert 'Inputs are the compared numbers' in index
    with pytest.raises(ValueError, match=r"\['n'\] lack a derivation"):
        StudyResult(ours={'n': 1}, expected={'n': 2})


def test_list_marks_circular_entries(capsys):
    assert reproduce.main(['--list']) == 0
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines() if ln.strip()}
    assert '[circular:' in lines['table-c2']
    assert '[circular:' not in lines['table-d2']
