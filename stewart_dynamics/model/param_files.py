"""
The ``--params-file`` arguments of a node and the sections of those files that apply to it.

rcl gives a node the ``ros__parameters`` of every section of every ``--params-file`` whose key
matches the node's fully qualified name (FQN, e.g. ``/robot/stewart_feedforward``). Key rules
(rcl's, tested over DDS in test/node/test_node_param_files.py): a key without a leading ``/`` is
rooted (``stewart_feedforward`` is ``/stewart_feedforward``, so it does NOT match inside a
namespace: the namespace trap); between the ``/`` a ``*`` token matches exactly one name token and
a ``**`` token any number (zero included), so ``/**`` matches every node and
``/**/stewart_feedforward`` the node in any namespace. Pure Python (``yaml`` only): the node
(:mod:`stewart_dynamics.node.node`) uses :func:`params_file_warning` to warn when a file was given
but none of its sections gave the node any of its own parameters.
"""

from __future__ import annotations

from pathlib import Path
from typing import Collection, List, Optional, Sequence

__all__ = ['params_files', 'key_matches', 'section_keys', 'params_file_warning']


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


def _flat_names(tree: object, prefix: str = '') -> List[str]:
    if not isinstance(tree, dict):
        return [prefix[:-1]]
    out: List[str] = []
    for k, v in tree.items():
        out += _flat_names(v, f'{prefix}{k}.')
    return out


def section_keys(path: str) -> dict:
    """
    Return ``{key: [parameter names]}`` of one parameter file (nested names dotted).

    An unreadable file or one that is not a mapping of sections gives ``{}`` (rcl itself refuses
    such a file before the node starts, with its own message).
    """
    import yaml

    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        return {}
    if not isinstance(doc, dict):
        return {}
    out = {}
    for key, section in doc.items():
        params = section.get('ros__parameters') if isinstance(section, dict) else None
        out[str(key)] = _flat_names(params) if isinstance(params, dict) else []
    return out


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
