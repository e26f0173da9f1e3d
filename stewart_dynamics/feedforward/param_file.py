"""
The node's configuration from a ROS 2 parameter file, for the offline tools (pure Python).

:func:`load_config` reads what the file gives the node ``stewart_feedforward`` (its plain section,
``/**/stewart_feedforward``, ``/**``: rcl's key rules, through
:func:`stewart_dynamics.model.param_files.node_parameters`) and builds the same
:class:`~stewart_dynamics.feedforward.config.FeedforwardConfig` the node builds: model, output
limits, synchroniser settings and output switches, validated as one batch by the one parameter
table.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Union

from stewart_dynamics.errors import ToolError
from stewart_dynamics.feedforward.config import (
    FeedforwardConfig,
    PARAMETERS_BY_NAME,
    unknown_overrides,
)
from stewart_dynamics.feedforward.topics import FEEDFORWARD_NODE
from stewart_dynamics.model.param_files import node_parameters

__all__ = ['ParameterFileError', 'load_config']

_log = logging.getLogger('stewart_dynamics')


class ParameterFileError(ToolError):
    """A parameter file that cannot be used: missing, not YAML, an invalid parameter (one line)."""


def load_config(
    path: Union[str, 'os.PathLike[str]'], node: str = FEEDFORWARD_NODE
) -> FeedforwardConfig:
    """
    Return the node's configuration from the parameter file ``path``.

    ``node``: the node's name or fully qualified name (``/robot/stewart_feedforward`` reads the
    sections that node gets in the namespace ``/robot``).

    Names the node does not declare are ignored, as the node ignores them, with one warning on
    the ``stewart_dynamics`` logger that names them (a typo such as ``platfrom.mass`` would
    otherwise leave the default silently; rclpy's own, e.g. ``use_sim_time``, are not named);
    every parameter the node declares is validated with the node's rules. Raises
    :class:`ParameterFileError` naming the file and the first bad parameter.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterFileError(f'parameter file {path}: no such file')
    try:
        section = node_parameters(path, node)
        unknown = unknown_overrides(section)
        if unknown:
            _log.warning(
                '%s: %s: no parameter of %s by that name, ignored (stewart-dynamics check names '
                'the nearest)', path, ', '.join(unknown), node,
            )
        values = {k: v for k, v in section.items() if k in PARAMETERS_BY_NAME}
        return FeedforwardConfig.from_values(values)
    except ValueError as exc:  # ParameterError, or the model refusing its warm-up pose
        raise ParameterFileError(f'{path}: {exc}') from None
