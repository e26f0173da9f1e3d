"""
The one parameter-file module: read a node's parameters from ROS 2 parameter files, write one.

rcl gives a node the ``ros__parameters`` of every section of every ``--params-file`` whose key
matches the node's fully qualified name (FQN, e.g. ``/robot/stewart_feedforward``). Key rules
(rcl's, tested over DDS in test/node/test_node_param_files.py): a key without a leading ``/`` is
rooted (``stewart_feedforward`` is ``/stewart_feedforward``, so it does NOT match inside a
namespace: the namespace trap); between the ``/`` a ``*`` token matches exactly one name token and
a ``**`` token any number (zero included), so ``/**`` matches every node and
``/**/stewart_feedforward`` the node in any namespace.

* :func:`node_parameters` reads the flat ``{dotted name: value}`` a node gets from one file (every
  matching section merged, the more specific key winning), :func:`key_matches` is the key rule;
* :func:`params_files` and :func:`params_file_warning`: the ``--params-file`` arguments of a
  process and the warning when none of their sections gave the node any of its parameters;
* :func:`write_parameter_file` writes a file from a template with a node's values changed,
  atomically (:func:`stewart_dynamics.paths.atomic_path`).

Pure Python (``yaml`` only); the node names are the callers' (``feedforward/topics.py``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Collection, Dict, List, Mapping, Optional, Sequence, Union

from stewart_dynamics.model.specs import ParameterError

__all__ = [
    'params_files',
    'key_matches',
    'fqn_of',
    'flatten',
    'read_parameter_file',
    'node_parameters',
    'section_keys',
    'params_file_warning',
    'write_parameter_file',
]

PathLike = Union[str, 'os.PathLike[str]']
#: The name ``ParameterError`` gives to a problem of the file itself (not of one parameter).
FILE = '<file>'


def params_files(argv: Sequence[str]) -> List[str]:
    """
    Return the ``--params-file`` paths of the ROS arguments in ``argv``, in order.

    ROS arguments are those between ``--ros-args`` and the next ``--`` (or the end); several
    ``--ros-args`` blocks are allowed, as in rcl.
    """
    out: List[str] = []
    in_ros = False
    args = list(argv)
    i = 0
    while i < len(args):
        a = args[i]
        if a == '--ros-args':
            in_ros = True
        elif a == '--':
            in_ros = False
        elif in_ros and a == '--params-file' and i + 1 < len(args):
            out.append(args[i + 1])
            i += 1
        i += 1
    return out


def _tokens(name: str) -> List[str]:
    return [t for t in name.strip('/').split('/') if t]


def key_matches(key: str, fqn: str) -> bool:
    """
    Return whether the parameter-file section ``key`` applies to the node ``fqn``.

    ``fqn``: the node's fully qualified name (``/ns/name``). A key without a leading ``/`` is
    rooted; ``*`` matches one token, ``**`` zero or more.
    """
    pattern, name = _tokens(key), _tokens(fqn)

    def match(p: int, n: int) -> bool:
        if p == len(pattern):
            return n == len(name)
        if pattern[p] == '**':
            return any(match(p + 1, k) for k in range(n, len(name) + 1))
        if n == len(name):
            return False
        return pattern[p] in ('*', name[n]) and match(p + 1, n + 1)

    return match(0, 0)


def fqn_of(node: str) -> str:
    """Return the fully qualified name of ``node`` (a bare name is rooted: ``/name``)."""
    return '/' + '/'.join(_tokens(node))


def flatten(tree: Mapping[str, Any], prefix: str = '') -> Dict[str, Any]:
    """Return the nested ``ros__parameters`` mapping ``tree`` as ``{dotted name: value}``."""
    out: Dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def read_parameter_file(path: PathLike) -> Dict[str, Mapping[str, Any]]:
    """
    Return the sections ``{key: ros__parameters}`` of a parameter file, checked as rcl reads it.

    Raises :class:`~stewart_dynamics.model.specs.ParameterError` (parameter ``<file>``) for a
    missing file, invalid YAML, a document that is not a mapping of sections, or a section
    without a ``ros__parameters`` mapping.
    """
    import yaml  # local: the core needs yaml for parameter files only

    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ParameterError(FILE, f'parameter file {path} does not exist') from None
    except yaml.YAMLError as exc:
        raise ParameterError(FILE, f'{path} is not valid YAML: {exc}') from None
    if not isinstance(doc, Mapping):
        raise ParameterError(FILE, f"{path} must map node names to 'ros__parameters'")
    out = {}
    for key, section in doc.items():
        params = section.get('ros__parameters') if isinstance(section, Mapping) else None
        if not isinstance(params, Mapping):
            raise ParameterError(FILE, f"{path}: section '{key}' must contain 'ros__parameters'")
        out[str(key)] = params
    return out


def _specificity(key: str) -> tuple:
    """Return the sort key of a matching section: fewer literal tokens first, ``**`` before."""
    tokens = _tokens(key)
    return (sum(t not in ('*', '**') for t in tokens), -tokens.count('**'), -tokens.count('*'))


def _matching_keys(sections: Mapping[str, Any], fqn: str) -> List[str]:
    """Return the keys of ``sections`` that apply to ``fqn``, least specific first (stable)."""
    return sorted((k for k in sections if key_matches(k, fqn)), key=_specificity)


def node_parameters(path: PathLike, node: str) -> Dict[str, Any]:
    """
    Return the parameters the file ``path`` gives the node ``node``, as a flat dict.

    ``node``: a node name or FQN (a bare name is rooted, as rcl roots a bare key). Every section
    whose key matches (:func:`key_matches`: ``/**``, ``/**/name``, ``name``, ``/ns/*``, ...) is
    merged, the more specific key winning (literal tokens over ``*`` over ``**``; the file's order
    among equals). Nested keys become dotted names (``geometry: base_anchors:`` ->
    ``geometry.base_anchors``). Raises :class:`~stewart_dynamics.model.specs.ParameterError` for
    a bad file (:func:`read_parameter_file`) or one with no section for the node.
    """
    sections = read_parameter_file(path)
    fqn = fqn_of(node)
    keys = _matching_keys(sections, fqn)
    if not keys:
        name = _tokens(fqn)[-1]
        raise ParameterError(
            FILE, f"{path} has no section for {fqn} ('{name}: ros__parameters:' or "
            f"'/**/{name}: ros__parameters:')"
        )
    flat: Dict[str, Any] = {}
    for key in keys:
        flat.update(flatten(sections[key]))
    return flat


def section_keys(path: PathLike) -> Dict[str, List[str]]:
    """
    Return ``{key: [parameter names]}`` of one parameter file (nested names dotted).

    A file :func:`read_parameter_file` refuses gives ``{}`` (rcl itself refuses such a file
    before the node starts, with its own message).
    """
    try:
        sections = read_parameter_file(path)
    except ParameterError:
        return {}
    return {key: list(flatten(params)) for key, params in sections.items()}


def params_file_warning(
    files: Sequence[str], fqn: str, own_names: Collection[str]
) -> Optional[str]:
    """
    Return the namespace-trap warning, or ``None`` when the files gave the node its parameters.

    The rule: at least one file was given, and no section whose key matches ``fqn`` sets any of
    ``own_names`` (the node's parameter table). The warning names the sections that look meant
    for the node (their last token is the node's name) but do not match, and the key to use.
    """
    if not files:
        return None
    name = _tokens(fqn)[-1]
    near: List[str] = []
    for path in files:
        for key, names in section_keys(path).items():
            if key_matches(key, fqn):
                if any(n in own_names for n in names):
                    return None
            elif _tokens(key)[-1:] == [name]:
                near.append(f"'{key}' in {path}")
    where = f'; the section(s) {", ".join(near)} do not match it' if near else ''
    return (
        f"no section of the parameter file(s) {', '.join(files)} sets a parameter of {fqn}"
        f'{where}: running on the defaults for them. Key the section '
        f"'/**/{name}:' (any namespace) or '{fqn}:'"
    )


def _nest(section: Dict[str, Any], dotted: str, value: Any) -> None:
    keys = dotted.split('.')
    for k in keys[:-1]:
        section = section.setdefault(k, {})
    section[keys[-1]] = value


def write_parameter_file(
    path: PathLike,
    template: PathLike,
    node: str,
    values: Mapping[str, Any],
    header: Sequence[str] = (),
) -> Path:
    """
    Write the parameter file ``template`` to ``path`` with ``values`` set for ``node``, atomically.

    ``values``: flat ``{dotted name: value}`` (plain numbers, lists, strings). They go, as nested
    keys, into the most specific section of the template that applies to ``node`` (or a new
    ``node:`` section); the template's other sections and parameters stay; ``header`` lines become
    ``#`` comments on top (the template's own comments are not kept). Written by
    :func:`~stewart_dynamics.paths.atomic_path`: a reader sees the old file or the new one
    (the parent directories are created).
    Raises :class:`~stewart_dynamics.paths.OutputPathError` for an output that is the template
    or an existing directory, :class:`~stewart_dynamics.model.specs.ParameterError` for a template
    it cannot read.
    """
    import yaml

    from stewart_dynamics.paths import atomic_path, check_output_path

    check_output_path(path, [template], file_output=True)
    sections = read_parameter_file(template)
    keys = _matching_keys(sections, fqn_of(node))
    key = keys[-1] if keys else node
    doc = {k: {'ros__parameters': dict(v)} for k, v in sections.items()}
    section = doc.setdefault(key, {'ros__parameters': {}})['ros__parameters']
    for name, value in values.items():
        _nest(section, name, value)
    body = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text(''.join(f'# {h}\n' for h in header) + body)
    return path
