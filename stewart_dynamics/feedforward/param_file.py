"""
The node's configuration from a ROS 2 parameter file, for the offline tools (pure Python).

:func:`load_config` reads the ``stewart_feedforward: ros__parameters:`` section (or its
``/**/stewart_feedforward`` / ``/**`` wildcards, as the node reads it) and builds the same
:class:`~stewart_dynamics.feedforward.config.FeedforwardConfig` the node builds: model, output
limits, synchroniser settings and output switches, validated as one batch by the one parameter
table.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Union

from stewart_dynamics.errors import ToolError
from stewart_dynamics.feedforward.config import FeedforwardConfig, PARAMETERS_BY_NAME
from stewart_dynamics.model.parameters import load_parameter_file

__all__ = ['ParameterFileError', 'load_config']


class ParameterFileError(ToolError):
    """A parameter file that cannot be used: missing, not YAML, an invalid parameter (one line)."""


def load_config(path: Union[str, 'os.PathLike[str]']) -> FeedforwardConfig:
    """
    Return the node's configuration from the parameter file ``path``.

    Names the node does not declare (e.g. rclpy's ``use_sim_time``) are ignored here; every
    parameter the node declares is validated with the node's rules. Raises
    :class:`ParameterFileError` naming the file and the first bad parameter.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterFileError(f'parameter file {path}: no such file')
    try:
        section = load_parameter_file(path, model_only=False)
        values = {k: v for k, v in section.items() if k in PARAMETERS_BY_NAME}
        return FeedforwardConfig.from_values(values)
    except ValueError as exc:  # ParameterError, or the model refusing its warm-up pose
        raise ParameterFileError(f'{path}: {exc}') from None
