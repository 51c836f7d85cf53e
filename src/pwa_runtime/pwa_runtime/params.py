"""One parameter table per node: ROS declarations, checks and documentation from one place.

A node lists its parameters once, as :class:`Param` rows of a :class:`ParamTable` (name,
default, unit, range or choices, description, source, whether it may change at run time).
From that table :meth:`ParamTable.declare` makes the ``declare_parameter`` calls with
``ParameterDescriptor`` (``FloatingPointRange``/``IntegerRange``, ``read_only`` for the ones
the node reads only at start) and installs the set-parameters callback that rejects a change
the node cannot honour, naming the parameter and the reason; :meth:`ParamTable.check` runs
the same checks without ROS (the launcher validates the YAML files before starting
processes), and :meth:`ParamTable.markdown` writes the README/docs table.

The module imports rclpy only inside :meth:`ParamTable.declare`, so tables can be imported,
checked and documented without ROS. It lives in ``pwa_runtime`` (the bottom of the import
graph) so that every package's node can use it; ``pwa_bringup.params`` collects the tables.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ['KINDS', 'Param', 'ParamTable', 'check_params_files', 'load_params_file',
           'nearest', 'params_files']

#: parameters rclpy declares itself on every node
ROS_OWN_PARAMS = ('use_sim_time', 'start_type_description_service')


def nearest(name: str, names: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``names`` (difflib), or ''."""
    close = difflib.get_close_matches(name, list(names), n=1, cutoff=0.6)
    return f' (did you mean {close[0]!r}?)' if close else ''


def params_files(args: Sequence[str] | None) -> list[str]:
    """The ``--params-file`` paths of a command line (after ``--ros-args``)."""
    out, args = [], list(args or ())
    for i, a in enumerate(args):
        if a == '--params-file' and i + 1 < len(args):
            out.append(args[i + 1])
        elif a.startswith('--params-file='):
            out.append(a.split('=', 1)[1])
    return out


def load_params_file(path: str) -> dict[str, Any]:
    """A ROS parameter file as a dict; ``ValueError`` with one line if it is missing, is
    not YAML or not a mapping of node sections."""
    import yaml

    try:
        with open(path, encoding='utf-8') as f:
            doc = yaml.safe_load(f)
    except OSError as exc:
        raise ValueError(f'parameter file {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        at = f' (line {where.line + 1}, column {where.column + 1})' if where else ''
        what = getattr(exc, 'problem', None) or type(exc).__name__
        raise ValueError(f'parameter file {path}: not valid YAML{at}: {what}') from None
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ValueError(f'parameter file {path}: expected node sections '
                         f'(node_name: {{ros__parameters: ...}}), got a {type(doc).__name__}')
    for key, section in doc.items():
        _check_section(path, str(key), section)
    return doc


def _check_section(path: str, key: str, section: Any) -> None:
    """A node section is ``{ros__parameters: {...}}`` or a namespace of sections."""
    bad = ValueError(f"parameter file {path}: section {key!r} needs a mapping "
                     "'ros__parameters'")
    if not isinstance(section, dict) or not section:
        raise bad
    if 'ros__parameters' in section:
        if len(section) != 1 or not isinstance(section['ros__parameters'], dict):
            raise bad
        return
    if not all(isinstance(v, dict) for v in section.values()):
        raise bad
    for sub, v in section.items():
        _check_section(path, f'{key}/{sub}', v)


def _section_node(key: Any) -> str | None:
    """The node name a section key addresses ('' = every node), None if no name."""
    if not isinstance(key, str):
        return None
    name = key.strip('/')
    if name in ('**', '*'):
        return ''
    return name.rsplit('/', 1)[-1]


def check_params_files(args: Sequence[str] | None, node_name: str) -> set[str]:
    """Check the ``--params-file`` files of ``args`` for node ``node_name``.

    Sections are recognised as rcl reads them: ``name:``, ``/name:``, ``/**/name:``,
    ``/ns/name:``, and ``/**:`` (every node). Raises ``ValueError`` (one line) for a file
    that is missing or no YAML, a section of this node without ``ros__parameters``, or a
    section whose name is close to this node's but matches no node (a misspelling).
    Returns the parameter names given only in wildcard (``/**``) sections: they may be
    meant for other nodes, so the unknown-parameter check spares them.
    """
    wildcard: set[str] = set()
    own: set[str] = set()
    for path in params_files(args):
        for key, section in load_params_file(path).items():
            name = _section_node(key)
            if name is None:
                raise ValueError(f'parameter file {path}: section {key!r} is not a node name')
            if name not in ('', node_name) and key not in ('**', '*'):
                if difflib.get_close_matches(name, [node_name], n=1, cutoff=0.75):
                    raise ValueError(f'parameter file {path}: section {key!r} matches no '
                                     f'node (did you mean {node_name!r}?)')
                continue
            if not isinstance(section, dict) or not isinstance(
                    section.get('ros__parameters'), dict):
                raise ValueError(f'parameter file {path}: section {key!r} needs a mapping '
                                 "'ros__parameters'")
            names = set(_flat(section['ros__parameters']))
            (wildcard if name == '' else own).update(names)
    return wildcard - own


def _flat(d: Mapping[str, Any], prefix: str = '') -> Iterable[str]:
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flat(v, f'{prefix}{k}.')
        else:
            yield f'{prefix}{k}'

KINDS = ('bool', 'int', 'float', 'str', 'float[]', 'str[]')


def _plain(value: Any) -> Any:
    """A parameter value as a plain Python value (arrays as lists)."""
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return list(value)
    return value


def _kind_of(default: Any) -> str:
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'int'
    if isinstance(default, float):
        return 'float'
    if isinstance(default, str):
        return 'str'
    if isinstance(default, (list, tuple)):
        if default and all(isinstance(v, str) for v in default):
            return 'str[]'
        return 'float[]'
    raise ValueError(f'Param: cannot infer the kind of default {default!r}')


@dataclass(frozen=True)
class Param:
    """One ROS parameter of a node.

    Parameters
    ----------
    name : str
        Parameter name (dots allowed for groups).
    default : bool, int, float, str or list
        Default value; its Python type fixes the ROS type unless ``kind`` is given.
    unit : str
        SI unit ('' for none).
    description : str
        One line for the descriptor and the README.
    range : (float, float), optional
        Inclusive bounds of an int/float (or of every entry of a float list).
    choices : tuple of str, optional
        Allowed values of a str parameter (or of every entry of a str list).
    dynamic : bool
        True if the node honours a change at run time; otherwise the parameter is
        ``read_only`` and a change is rejected.
    source : str
        Where the default comes from (thesis table/equation, script), '' if a setting.
    kind : str, optional
        One of :data:`KINDS`; needed for an empty list default.
    """

    name: str
    default: Any
    unit: str
    description: str
    range: tuple[float, float] | None = None
    choices: tuple[str, ...] | None = None
    dynamic: bool = False
    source: str = ''
    kind: str = ''

    def __post_init__(self) -> None:
        kind = self.kind or _kind_of(self.default)
        if kind not in KINDS:
            raise ValueError(f'Param {self.name!r}: kind must be one of {KINDS}, got {kind!r}')
        object.__setattr__(self, 'kind', kind)
        if isinstance(self.default, tuple):
            object.__setattr__(self, 'default', list(self.default))
        if self.range is not None:
            lo, hi = self.range
            if not lo <= hi:
                raise ValueError(f'Param {self.name!r}: range {self.range} is empty')
        self.check(self.default)

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's kind, or raise ``ValueError``."""
        kind = self.kind

        def bad(why: str) -> ValueError:
            return ValueError(f'parameter {self.name!r} = {value!r}: {why}')

        if kind == 'bool':
            if not isinstance(value, bool):
                raise bad('must be true or false')
            return value
        if kind in ('int', 'float'):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise bad(f'must be a number ({kind})')
            if kind == 'int' and not float(value).is_integer():
                raise bad('must be an integer')
            v = int(value) if kind == 'int' else float(value)
            self._check_range(v, bad)
            return v
        if kind == 'str':
            if not isinstance(value, str):
                raise bad('must be a string')
            if self.choices is not None and value not in self.choices:
                raise bad(f'must be one of {list(self.choices)}')
            return value
        if not isinstance(value, (list, tuple)):
            raise bad(f'must be a list ({kind})')
        if kind == 'str[]':
            for v in value:
                if not isinstance(v, str):
                    raise bad(f'entry {v!r} is not a string')
                if self.choices is not None and v not in self.choices:
                    raise bad(f'entry {v!r} must be one of {list(self.choices)}')
            return list(value)
        out = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise bad(f'entry {v!r} is not a number')
            self._check_range(float(v), bad)
            out.append(float(v))
        return out

    def _check_range(self, v: float, bad: Callable[[str], ValueError]) -> None:
        if not math.isfinite(v):
            raise bad('must be finite')
        if self.range is not None and not self.range[0] <= v <= self.range[1]:
            raise bad(f'outside the range [{self.range[0]}, {self.range[1]}]')


@dataclass(frozen=True)
class ParamTable:
    """The parameters of one node (executable ``node``), in declaration order."""

    node: str
    params: tuple[Param, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, 'params', tuple(self.params))
        names = [p.name for p in self.params]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f'ParamTable {self.node!r}: duplicate parameters {sorted(dup)}')

    def __getitem__(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(f'node {self.node!r} has no parameter {name!r} '
                       f'(parameters: {", ".join(self.names)})')

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names in declaration order."""
        return tuple(p.name for p in self.params)

    def defaults(self) -> dict[str, Any]:
        """Name -> default value."""
        return {p.name: p.default for p in self.params}

    def check(self, values: Mapping[str, Any], *, complete: bool = False) -> dict[str, Any]:
        """Check a name -> value mapping (e.g. a node's section of a YAML file).

        Returns the defaults overridden by ``values``, converted. Raises ``ValueError``
        naming the node and parameter for an unknown name or a bad value (``complete``:
        every parameter must be given).
        """
        out = self.defaults()
        for name, value in values.items():
            if name not in out:
                raise ValueError(f'node {self.node!r}: unknown parameter {name!r} '
                                 f'(known: {", ".join(self.names)})')
            try:
                out[name] = self[name].check(value)
            except ValueError as exc:
                raise ValueError(f'node {self.node!r}: {exc}') from None
        if complete:
            missing = [n for n in self.names if n not in values]
            if missing:
                raise ValueError(f'node {self.node!r}: parameters not given: {missing}')
        return out

    def declare(self, node: Any,
                on_change: Callable[[str, Any], str | None] | None = None,
                on_check: Callable[[dict[str, Any]], str | None] | None = None,
                spare: Iterable[str] = ()) -> dict[str, Any]:
        """Declare every parameter on an rclpy node and guard later changes.

        Parameters
        ----------
        node : rclpy.node.Node
            The node.
        on_change : callable, optional
            ``on_change(name, value)`` applies a dynamic parameter's new value; called
            only once the whole set passed every check (a set is applied wholly or not
            at all). A returned string is logged as a warning (the check belongs in
            ``on_check``).
        on_check : callable, optional
            ``on_check({name: value}) -> None or reason``: the node's own checks of a whole
            set (after the table's), before anything is applied; a reason rejects the set.
        spare : iterable of str
            Given parameters that may be unknown to this node (from ``/**`` sections, see
            :func:`check_params_files`).

        Returns
        -------
        dict
            Name -> value as declared (YAML/command-line overrides applied and checked).

        Raises
        ------
        ValueError
            A value from the parameter file or command line fails the table's checks, or
            names a parameter this node does not have (the nearest known name is given).
        """
        from rcl_interfaces.msg import (
            FloatingPointRange,
            IntegerRange,
            ParameterDescriptor,
            SetParametersResult,
        )
        from rclpy.parameter import Parameter

        ptype = {'bool': Parameter.Type.BOOL, 'int': Parameter.Type.INTEGER,
                 'float': Parameter.Type.DOUBLE, 'str': Parameter.Type.STRING,
                 'float[]': Parameter.Type.DOUBLE_ARRAY,
                 'str[]': Parameter.Type.STRING_ARRAY}
        values: dict[str, Any] = {}
        overrides = getattr(node, '_parameter_overrides', {})
        known = set(self.names) | set(ROS_OWN_PARAMS)
        spare = set(spare) | set(getattr(node, 'pwa_spare_params', ()))
        for name in sorted(overrides):
            if name not in known and name not in spare and not name.startswith('qos_overrides.'):
                raise ValueError(f'node {self.node!r}: unknown parameter {name!r}'
                                 f'{nearest(name, self.names)}')
        for p in self.params:
            text = p.description + (f' [{p.unit}]' if p.unit else '')
            if p.choices:
                text += f' (one of: {", ".join(p.choices)})'
            desc = ParameterDescriptor(name=p.name, type=ptype[p.kind].value, description=text,
                                       read_only=not p.dynamic)
            if p.range is not None and p.kind == 'float':
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(p.range[0]), to_value=float(p.range[1]), step=0.0)]
            elif p.range is not None and p.kind == 'int':
                desc.integer_range = [IntegerRange(
                    from_value=int(p.range[0]), to_value=int(p.range[1]), step=1)]
            default = p.default
            if isinstance(default, list) and not default:
                default = ptype[p.kind]  # typed, value-less declaration
            given = overrides.get(p.name)
            if given is not None and given.value is None:   # YAML [] : no typed value
                del overrides[p.name]
            elif given is not None:
                # check the user's value with the table first (one clear line, and an
                # integer for a float parameter accepted, as ROS users type it: t_end:=2)
                try:
                    value = p.check(_plain(given.value))
                except ValueError as exc:
                    raise ValueError(f'node {self.node!r}: {exc}') from None
                overrides[p.name] = Parameter(p.name, ptype[p.kind], value)
            param = node.declare_parameter(p.name, default, desc)
            value = param.value
            if value is None and isinstance(p.default, list):
                value = []
            try:
                values[p.name] = p.check(_plain(value))
            except ValueError as exc:
                raise ValueError(f'node {self.node!r}: {exc}') from None

        def _on_set(params: list) -> Any:
            batch: dict[str, Any] = {}
            for prm in params:
                if prm.name not in self.names and (prm.name in ROS_OWN_PARAMS
                                                   or prm.name.startswith('qos_overrides.')):
                    continue   # rclpy's own parameters (its checks apply)
                try:
                    spec = self[prm.name]
                except KeyError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
                if not spec.dynamic:
                    return SetParametersResult(
                        successful=False,
                        reason=f'parameter {prm.name!r} is read at start only; restart the '
                               f'node to change it')
                try:
                    batch[prm.name] = spec.check(_plain(prm.value))
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            if on_check is not None and batch:
                reason = on_check(dict(batch))
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
            if on_change is not None:
                for name, value in batch.items():
                    reason = on_change(name, value)
                    if reason:
                        node.get_logger().warning(f'parameter {name!r}: {reason}')
            return SetParametersResult(successful=True)

        node.add_on_set_parameters_callback(_on_set)
        return values

    def help_text(self) -> str:
        """The parameters as ``--help`` prints them: name, default, unit, range, description."""
        rows = []
        for p in self.params:
            rng = (f' in [{p.range[0]:g}, {p.range[1]:g}]' if p.range is not None else
                   f' in {{{", ".join(p.choices)}}}' if p.choices else '')
            unit = f' {p.unit}' if p.unit and p.unit != '1' else ''
            dyn = ', settable at run time' if p.dynamic else ''
            rows.append(f'  {p.name} (default {p.default!r}{unit}{rng}{dyn})\n'
                        f'      {p.description}')
        return '\n'.join(rows) + '\n'

    def markdown(self) -> str:
        """Markdown table of the parameters (name, default, unit, range, description)."""
        rows = [f'**{self.node}**', '',
                '| parameter | default | unit | range / choices | runtime | description |',
                '|---|---|---|---|---|---|']
        for p in self.params:
            rng = ''
            if p.range is not None:
                rng = f'[{p.range[0]:g}, {p.range[1]:g}]'
            elif p.choices:
                rng = ' \\| '.join(p.choices)
            desc = p.description + (f' (source: {p.source})' if p.source else '')
            rows.append(f'| `{p.name}` | `{p.default!r}` | {p.unit} | {rng} | '
                        f'{"yes" if p.dynamic else "no"} | {desc} |')
        return '\n'.join(rows) + '\n'
