"""PWA model files: a versioned, human-editable YAML form of a :class:`PWASystem`.

A model file names its variables (with units), declares its domain and says where every
number comes from. The cells are given in one of two ways:

- ``cells:`` a list of cells, each ``G`` (rows over ``[x; u; 1]``, the cell is
  ``G [x; u; 1] >= 0``), ``A``, ``B``, ``f`` and optionally ``C``, ``D``, ``g``;
- ``grid:`` the affine part of the dynamics and a list of 1-D piecewise-affine
  *characteristics* ``phi(v)`` of one variable ``v`` (a state or an input), each entering
  the state derivatives through a column ``e``::

      x_dot = A x + B u + f + sum_j e_j phi_j(v_j)

  The cells are the combinations of the characteristics' cells (:func:`grid_system`;
  characteristics of the same variable share one split at the union of their breaks), so
  the partition is a grid and the checks and the simulation use its index.

Format version 1 (``pwa_model: 1``)::

    pwa_model: 1
    name: pendulum
    description: free text
    states:  [{name: theta, unit: rad}, {name: omega, unit: rad/s}]
    inputs:  [{name: tau, unit: N m}]
    outputs: [{name: theta, unit: rad}]        # optional; with cells/grid C (default y = x)
    domain: {theta: [-3.2, 3.2], omega: [-12.0, 12.0], tau: [-4.0, 4.0]}
    sources: {m: 'data sheet', ...}             # optional: the source of each parameter
    grid:
      affine: {A: [[0.0, 1.0], [0.0, -0.5]], B: [[0.0], [0.0]], f: [0.0, 0.0],
               source: 'viscous friction b/(m l^2)'}
      characteristics:
        - {name: gravity, of: theta, enters: {omega: -9.81}, breaks: [...], slopes: [...],
           offsets: [...], source: 'sin(theta), secant cuts, max error 1e-3'}

Floats are written with ``repr`` (PyYAML's float representer), so a saved model reads back
bit for bit (:func:`save_model` then :func:`load_model` gives equal arrays). Errors while
loading name the file, the cell or characteristic and the row.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .piecewise import PiecewiseAffine1D
from .system import Cell, PWASystem, grid_system

__all__ = ['FORMAT_VERSION', 'Variable', 'Characteristic', 'PWAModel', 'load_model',
           'save_model', 'model_from_dict', 'model_to_dict']

FORMAT_VERSION = 1


@dataclass(frozen=True)
class Variable:
    """A named state, input or output with its unit (SI, free text such as ``'N m'``)."""

    name: str
    unit: str = ''


@dataclass(frozen=True)
class Characteristic:
    """A 1-D piecewise-affine characteristic ``phi(v)`` of the variable ``of``, entering the
    state derivatives as ``x_dot += enters * phi(v)`` (``enters``: one float per state)."""

    name: str
    of: str
    pwa: PiecewiseAffine1D
    enters: tuple[float, ...]
    source: str = ''


@dataclass
class PWAModel:
    """A PWA system with its names, units, domain and sources (one model file).

    ``system`` is the :class:`PWASystem`; ``grid`` (``affine``, ``characteristics``) is
    kept when the model was given as a grid, so that :func:`save_model` writes it back as one.
    """

    name: str
    states: tuple[Variable, ...]
    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    system: PWASystem
    description: str = ''
    sources: dict[str, str] = field(default_factory=dict)
    affine: dict | None = None
    characteristics: tuple[Characteristic, ...] = ()
    cell_sources: dict[str, str] = field(default_factory=dict)

    @property
    def variables(self) -> tuple[Variable, ...]:
        """``states + inputs``: the entries of ``z = [x; u]``."""
        return self.states + self.inputs

    def index(self, name: str) -> int:
        """Position of the state or input ``name`` in ``[x; u]``."""
        names = [v.name for v in self.variables]
        if name not in names:
            raise ValueError(f'model {self.name!r}: no state or input named {name!r}; '
                             f'variables are {names}')
        return names.index(name)

    @classmethod
    def from_grid(cls, name: str, states, inputs, affine: Mapping,
                  characteristics: Sequence[Characteristic], domain: Mapping,
                  outputs=None, description: str = '', sources=None) -> PWAModel:
        """Build the grid form: ``affine`` has ``A``, ``B``, ``f`` (and optionally ``C``,
        ``D``, ``g``, ``source``); ``domain`` maps every state and input name to (lo, hi)."""
        d = {'pwa_model': FORMAT_VERSION, 'name': name, 'description': description,
             'states': [_var_dict(v) for v in states], 'inputs': [_var_dict(v) for v in inputs],
             'domain': {k: [float(a), float(b)] for k, (a, b) in domain.items()},
             'sources': dict(sources or {}),
             'grid': {'affine': {k: _plain(v) for k, v in affine.items()},
                      'characteristics': [_char_dict(c, [_as_var(v).name for v in states])
                                          for c in characteristics]}}
        if outputs is not None:
            d['outputs'] = [_var_dict(v) for v in outputs]
        return model_from_dict(d)


def _as_var(v) -> Variable:
    if isinstance(v, Variable):
        return v
    if isinstance(v, str):
        return Variable(v)
    return Variable(str(v[0]), str(v[1]) if len(v) > 1 else '')


def _var_dict(v) -> dict:
    v = _as_var(v)
    return {'name': v.name, 'unit': v.unit}


def _plain(v):
    if isinstance(v, str):
        return v
    a = np.asarray(v, dtype=float)
    return a.tolist()


def _char_dict(c: Characteristic, state_names: Sequence[str]) -> dict:
    out = {'name': c.name, 'of': c.of,
           'enters': {s: float(e) for s, e in zip(state_names, c.enters) if e != 0.0},
           'breaks': list(c.pwa.breaks), 'slopes': list(c.pwa.slopes),
           'offsets': list(c.pwa.offsets)}
    default = tuple(f'cell {i}' for i in range(c.pwa.n_cells))
    if c.pwa.names != default:
        out['cell_names'] = list(c.pwa.names)
    if c.source:
        out['source'] = c.source
    return out


# ---------------------------------------------------------------- parsing helpers
class _Ctx:
    def __init__(self, where: str) -> None:
        self.where = where

    def fail(self, what: str):
        raise ValueError(f'{self.where}: {what}')


def _floats(ctx: _Ctx, what: str, value, n: int | None = None) -> list[float]:
    if not isinstance(value, (list, tuple)):
        ctx.fail(f'{what} must be a list of numbers, got {value!r}')
    out = []
    for j, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            ctx.fail(f'{what}[{j}] = {v!r} is not a number')
        if not np.isfinite(v):
            ctx.fail(f'{what}[{j}] = {v!r} is not finite')
        out.append(float(v))
    if n is not None and len(out) != n:
        ctx.fail(f'{what} has {len(out)} entries, expected {n}')
    return out


def _matrix(ctx: _Ctx, what: str, value, rows: int | None, cols: int, over: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)):
        ctx.fail(f'{what} must be a list of rows, got {value!r}')
    if rows is not None and len(value) != rows:
        ctx.fail(f'{what} has {len(value)} rows, expected {rows}')
    out = []
    for i, row in enumerate(value):
        if not isinstance(row, (list, tuple)):
            ctx.fail(f'{what} row {i} must be a list of {cols} numbers over {over}, got '
                     f'{row!r}')
        if len(row) != cols:
            ctx.fail(f'{what} row {i} has {len(row)} entries, expected {cols} over {over}')
        out.append(_floats(ctx, f'{what} row {i}', row))
    return np.array(out, dtype=float).reshape(len(out), cols)


def _variables(ctx: _Ctx, what: str, value) -> tuple[Variable, ...]:
    if value is None:
        return ()
    if not isinstance(value, list):
        ctx.fail(f'{what} must be a list of {{name, unit}}')
    out = []
    for i, v in enumerate(value):
        if isinstance(v, str):
            v = {'name': v}
        if not isinstance(v, dict) or 'name' not in v:
            ctx.fail(f'{what}[{i}] must have a name, got {v!r}')
        extra = set(v) - {'name', 'unit', 'source'}
        if extra:
            ctx.fail(f'{what}[{i}] ({v["name"]}): unknown keys {sorted(extra)}')
        out.append(Variable(str(v['name']), str(v.get('unit', ''))))
    names = [v.name for v in out]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        ctx.fail(f'{what}: names {sorted(dup)} appear twice')
    return tuple(out)


def model_from_dict(d: Mapping, where: str = 'model') -> PWAModel:
    """Parse the mapping of a model file (see the module docstring); ``where`` names it in
    errors."""
    ctx = _Ctx(where)
    if not isinstance(d, Mapping):
        ctx.fail('a model file must be a mapping')
    version = d.get('pwa_model')
    if version != FORMAT_VERSION:
        ctx.fail(f'pwa_model: {version!r}: this reader knows format version '
                 f'{FORMAT_VERSION} (write "pwa_model: {FORMAT_VERSION}" first)')
    known = {'pwa_model', 'name', 'description', 'states', 'inputs', 'outputs', 'domain',
             'sources', 'cells', 'grid'}
    extra = set(d) - known
    if extra:
        ctx.fail(f'unknown keys {sorted(extra)}; known: {sorted(known)}')
    name = str(d.get('name', 'model'))
    states = _variables(ctx, 'states', d.get('states'))
    inputs = _variables(ctx, 'inputs', d.get('inputs'))
    if not states:
        ctx.fail('states: at least one state is needed')
    clash = {v.name for v in states} & {v.name for v in inputs}
    if clash:
        ctx.fail(f'{sorted(clash)} named both as a state and an input')
    nx, nu = len(states), len(inputs)
    names = [v.name for v in states + inputs]
    over = '[' + ', '.join(names + ['1']) + ']'
    dom_raw = d.get('domain')
    if not isinstance(dom_raw, Mapping):
        ctx.fail(f'domain must map each of {names} to [lo, hi]')
    missing = [n for n in names if n not in dom_raw]
    if missing:
        ctx.fail(f'domain: no range for {missing}')
    extra = set(dom_raw) - set(names)
    if extra:
        ctx.fail(f'domain: {sorted(extra)} are not states or inputs')
    domain = []
    for n in names:
        lo, hi = _floats(ctx, f'domain.{n}', dom_raw[n], 2)
        if not lo < hi:
            ctx.fail(f'domain.{n} = [{lo}, {hi}] needs lo < hi')
        domain.append((lo, hi))
    sources = d.get('sources') or {}
    if not isinstance(sources, Mapping):
        ctx.fail('sources must map names to text')
    sources = {str(k): str(v) for k, v in sources.items()}
    outputs = _variables(ctx, 'outputs', d.get('outputs'))
    if ('cells' in d) == ('grid' in d):
        ctx.fail('give exactly one of cells: and grid:')
    if 'cells' in d:
        cells, cell_sources = _cells(ctx, d['cells'], nx, nu, over, names)
        system = PWASystem(cells, nx, nu, domain=domain)
        affine, chars = None, ()
    else:
        system, affine, chars = _grid(ctx, d['grid'], states, inputs, over, domain)
        cell_sources = {}
    n_y = system.cells[0].C.shape[0]
    if not outputs:
        if n_y != nx:
            ctx.fail(f'C has {n_y} rows: name the outputs (outputs:)')
        outputs = states
    elif len(outputs) != n_y:
        ctx.fail(f'outputs: {len(outputs)} names for {n_y} output rows of C')
    return PWAModel(name, states, inputs, outputs, system, str(d.get('description', '')),
                    sources, affine, chars, cell_sources)


def _cells(ctx: _Ctx, raw, nx: int, nu: int, over: str, names):
    if not isinstance(raw, list) or not raw:
        ctx.fail('cells must be a non-empty list')
    cells, srcs = [], {}
    xs = '[' + ', '.join(names[:nx]) + ']'
    us = '[' + ', '.join(names[nx:]) + ']'
    for i, c in enumerate(raw):
        if not isinstance(c, Mapping) or 'name' not in c:
            ctx.fail(f'cells[{i}] must be a mapping with a name')
        cname = str(c['name'])
        cc = _Ctx(f'{ctx.where}: cell {cname!r}')
        extra = set(c) - {'name', 'G', 'A', 'B', 'f', 'C', 'D', 'g', 'source'}
        if extra:
            cc.fail(f'unknown keys {sorted(extra)}')
        for key in ('G', 'A', 'f'):
            if key not in c:
                cc.fail(f'{key} is missing')
        G = _matrix(cc, 'G', c['G'], None, nx + nu + 1, over)
        A = _matrix(cc, 'A', c['A'], nx, nx, xs)
        B = _matrix(cc, 'B', c.get('B', [[0.0] * nu] * nx), nx, nu, us) if nu else None
        f = _floats(cc, 'f', c['f'], nx)
        C = D = g = None
        if 'C' in c:
            C = _matrix(cc, 'C', c['C'], None, nx, xs)
            if 'D' in c:
                D = _matrix(cc, 'D', c['D'], len(C), nu, us)
            if 'g' in c:
                g = _floats(cc, 'g', c['g'], len(C))
        elif 'D' in c or 'g' in c:
            cc.fail('D and g need C')
        cells.append(Cell(cname, G, A, B, f, C, D, g))
        if 'source' in c:
            srcs[cname] = str(c['source'])
    return cells, srcs


def _grid(ctx: _Ctx, raw, states, inputs, over: str, domain):
    if not isinstance(raw, Mapping) or 'affine' not in raw:
        ctx.fail('grid must have affine: (A, B, f) and characteristics:')
    extra = set(raw) - {'affine', 'characteristics'}
    if extra:
        ctx.fail(f'grid: unknown keys {sorted(extra)}')
    nx, nu = len(states), len(inputs)
    snames = [v.name for v in states]
    names = snames + [v.name for v in inputs]
    xs = '[' + ', '.join(snames) + ']'
    us = '[' + ', '.join(names[nx:]) + ']'
    aff = raw['affine']
    ac = _Ctx(f'{ctx.where}: grid.affine')
    if not isinstance(aff, Mapping):
        ac.fail('must be a mapping with A, B, f')
    extra = set(aff) - {'A', 'B', 'f', 'C', 'D', 'g', 'source'}
    if extra:
        ac.fail(f'unknown keys {sorted(extra)}')
    A = _matrix(ac, 'A', aff.get('A'), nx, nx, xs)
    B = _matrix(ac, 'B', aff.get('B', [[0.0] * nu] * nx), nx, nu, us) if nu else \
        np.zeros((nx, 0))
    f = np.array(_floats(ac, 'f', aff.get('f', [0.0] * nx), nx))
    C = _matrix(ac, 'C', aff['C'], None, nx, xs) if 'C' in aff else np.eye(nx)
    D = _matrix(ac, 'D', aff['D'], len(C), nu, us) if 'D' in aff else np.zeros((len(C), nu))
    g = np.array(_floats(ac, 'g', aff['g'], len(C))) if 'g' in aff else np.zeros(len(C))
    chars = []
    raw_chars = raw.get('characteristics') or []
    if not isinstance(raw_chars, list):
        ctx.fail('grid.characteristics must be a list')
    for i, ch in enumerate(raw_chars):
        if not isinstance(ch, Mapping) or 'name' not in ch:
            ctx.fail(f'grid.characteristics[{i}] must be a mapping with a name')
        cc = _Ctx(f'{ctx.where}: characteristic {ch["name"]!r}')
        extra = set(ch) - {'name', 'of', 'enters', 'breaks', 'slopes', 'offsets',
                           'cell_names', 'source'}
        if extra:
            cc.fail(f'unknown keys {sorted(extra)}')
        of = ch.get('of')
        if of not in names:
            cc.fail(f'of: {of!r} is not a state or input (one of {names})')
        ent = ch.get('enters')
        if not isinstance(ent, Mapping) or not ent:
            cc.fail(f'enters must map state names to coefficients, e.g. {{{snames[-1]}: 1.0}}')
        e = np.zeros(nx)
        for s, v in ent.items():
            if s not in snames:
                cc.fail(f'enters: {s!r} is not a state (one of {snames})')
            e[snames.index(s)] = _floats(cc, f'enters.{s}', [v])[0]
        br = _floats(cc, 'breaks', ch.get('breaks', []))
        k = _floats(cc, 'slopes', ch.get('slopes'), len(br) + 1)
        dd = _floats(cc, 'offsets', ch.get('offsets'), len(br) + 1)
        for j in range(len(br) - 1):
            if not br[j] < br[j + 1]:
                cc.fail(f'breaks[{j}] = {br[j]} and breaks[{j + 1}] = {br[j + 1]} are not '
                        'increasing')
        cn = ch.get('cell_names', ())
        if cn and len(cn) != len(k):
            cc.fail(f'cell_names has {len(cn)} names for {len(k)} cells')
        pwa = PiecewiseAffine1D(tuple(br), tuple(k), tuple(dd), tuple(str(c) for c in cn))
        chars.append(Characteristic(str(ch['name']), of, pwa, tuple(e.tolist()),
                                    str(ch.get('source', ''))))
    system = build_grid(A, B, f, C, D, g, chars, names, domain)
    affine = {'A': A.tolist(), 'B': B.tolist(), 'f': f.tolist()}
    for key, val, dflt in (('C', C, np.eye(nx)), ('D', D, np.zeros((len(C), nu))),
                           ('g', g, np.zeros(len(C)))):
        if val.shape != dflt.shape or np.any(val != dflt):
            affine[key] = val.tolist()
    if 'source' in aff:
        affine['source'] = str(aff['source'])
    return system, affine, tuple(chars)


def build_grid(A, B, f, C, D, g, chars: Sequence[Characteristic], names: Sequence[str],
               domain) -> PWASystem:
    """The :class:`PWASystem` of the grid form: one split per variable that some
    characteristic depends on (at the union of their breaks, in order of first appearance);
    in each cell every characteristic contributes its active piece ``k v + d`` as
    ``e k e_v^T`` to ``[A, B]`` and ``e d`` to ``f``."""
    nx = A.shape[0]
    nz = len(names)
    order: list[str] = []
    for c in chars:
        if c.of not in order:
            order.append(c.of)
    splits = []
    pieces = []    # per split: list over merged cells of [(char, piece index)]
    for v in order:
        mine = [c for c in chars if c.of == v]
        br = sorted(set(b for c in mine for b in c.pwa.breaks))
        edges = [br[0] - 1.0] + [0.5 * (a + b) for a, b in zip(br, br[1:])] + [br[-1] + 1.0] \
            if br else [0.0]
        per = []
        for mid in edges:
            per.append([(c, int(c.pwa.cell(mid))) for c in mine])
        if len(mine) == 1:
            cell_names = mine[0].pwa.names if br else ('all',)
        else:
            cell_names = tuple('/'.join(c.pwa.names[i] for c, i in p) for p in per)
        if not br:
            cell_names = ('all',)
        splits.append((names.index(v), PiecewiseAffine1D(tuple(br), (0.0,) * len(per),
                                                         (0.0,) * len(per), cell_names)
                       if br else ()))
        pieces.append(per)

    AB0 = np.hstack([A, B])

    def dyn(idx):
        AB = AB0.copy()
        ff = np.array(f, dtype=float).copy()
        for s, i in enumerate(idx):
            j = splits[s][0]
            for c, p in pieces[s][i]:
                e = np.asarray(c.enters)
                AB[:, j] += e * c.pwa.slopes[p]
                ff += e * c.pwa.offsets[p]
        return AB[:, :nx], AB[:, nx:], ff, C, D, g

    if not splits:
        cell = Cell('all', np.zeros((0, nz + 1)), A, B, f, C, D, g)
        return PWASystem([cell], nx, nz - nx, domain=domain)
    return grid_system(splits, nx, nz - nx, dyn, domain=domain)


# ---------------------------------------------------------------- writing
def model_to_dict(model: PWAModel) -> dict:
    """The mapping :func:`save_model` writes (inverse of :func:`model_from_dict`)."""
    s = model.system
    names = [v.name for v in model.variables]
    d = {'pwa_model': FORMAT_VERSION, 'name': model.name}
    if model.description:
        d['description'] = model.description
    d['states'] = [_var_dict(v) for v in model.states]
    d['inputs'] = [_var_dict(v) for v in model.inputs]
    if model.outputs != model.states:
        d['outputs'] = [_var_dict(v) for v in model.outputs]
    d['domain'] = {n: [float(lo), float(hi)] for n, (lo, hi) in zip(names, s.domain)}
    if model.sources:
        d['sources'] = dict(model.sources)
    if model.affine is not None:
        d['grid'] = {'affine': dict(model.affine),
                     'characteristics': [_char_dict(c, [v.name for v in model.states])
                                         for c in model.characteristics]}
        return d
    cells = []
    for c in s.cells:
        e = {'name': c.name, 'G': c.G.tolist(), 'A': c.A.tolist()}
        if s.n_u:
            e['B'] = c.B.tolist()
        e['f'] = c.f.tolist()
        if c.C.shape != (s.n_x, s.n_x) or np.any(c.C != np.eye(s.n_x)) or np.any(c.D) or \
                np.any(c.g):
            e['C'] = c.C.tolist()
            if s.n_u:
                e['D'] = c.D.tolist()
            e['g'] = c.g.tolist()
        if c.name in model.cell_sources:
            e['source'] = model.cell_sources[c.name]
        cells.append(e)
    d['cells'] = cells
    return d


class _Dumper:
    """A SafeDumper writing lists of numbers in flow style ``[a, b]`` (rows of a matrix on
    one line each) and mappings in block style."""

    @staticmethod
    def make():
        import yaml

        class D(yaml.SafeDumper):
            pass

        def seq(dumper, data):
            flow = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data)
            return dumper.represent_sequence('tag:yaml.org,2002:seq', data, flow_style=flow)

        D.add_representer(list, seq)
        return D


def dumps_model(model: PWAModel) -> str:
    """The model file text."""
    import yaml

    head = (f'# PWA model file (format {FORMAT_VERSION}), see pwa_plant.pwa.modelfile; '
            'read with load_model or `pwa info`\n')
    return head + yaml.dump(model_to_dict(model), Dumper=_Dumper.make(), sort_keys=False,
                            width=99, allow_unicode=True)


def save_model(model: PWAModel, path) -> Path:
    """Write ``model`` to ``path`` (YAML); floats as ``repr``, so loading is exact."""
    path = Path(path)
    path.write_text(dumps_model(model))
    return path


def load_model(path) -> PWAModel:
    """Read a model file; a malformed one raises ``ValueError`` naming the file, the cell or
    characteristic and the row."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f'{path}: cannot read ({exc.strerror})') from None
    try:
        # libyaml's parser when present (the same safe constructor, ~10x faster: a closed
        # loop of hundreds of cells took seconds to read with the pure-Python one)
        d = yaml.load(text, Loader=getattr(yaml, 'CSafeLoader', yaml.SafeLoader))
    except yaml.YAMLError as exc:
        raise ValueError(f'{path}: not valid YAML ({exc})') from None
    return model_from_dict(d, where=str(path))
