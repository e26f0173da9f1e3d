"""
Where a replay's outputs go: the output bag, encoded in batches, and the rule that protects inputs.

:class:`OutputWriter` encodes what each ``compute()`` publishes with the vectorised codec
(:mod:`stewart_dynamics.tools.cdr`: ``sensor_msgs/JointState``, ``std_msgs/Float64MultiArray``)
and writes the payloads as they are (:meth:`~stewart_dynamics.tools.bags.BagWriter.write_rows`),
one row per setpoint in stamp order, so that the output bag is written as the replay goes and
nothing accumulates. :func:`check_output_path` refuses an output that would replace or sit inside
an input (the writer replaces what is at its path when it closes); every verb that writes checks
its output with it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, List, Optional, Tuple

import numpy as np

from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import Outputs
from stewart_dynamics.tools.bags import BagWriter
from stewart_dynamics.tools.bags.container import PathLike
from stewart_dynamics.tools.errors import ToolError

__all__ = [
    'MOTOR_FEEDFORWARD',
    'OutputPathError',
    'check_output_path',
    'output_topics',
    'OutputWriter',
]

#: The motors' feedforward (``sensor_msgs/JointState``: names ``actuator.joint_names``, position =
#: motor angles [rad], velocity [rad/s], effort = motor torques [N m]), written by a replay with
#: ``motor_feedforward=True``: the node's topic of the topic table.
MOTOR_FEEDFORWARD = topics.MOTOR_FEEDFORWARD


class OutputPathError(ToolError):
    """An output path that is an input, inside one or contains one (one line, exit 2)."""


def _same_file(a: Path, b: Path) -> bool:
    if a == b:
        return True
    if a.exists() and b.exists():
        try:
            return os.path.samefile(a, b)
        except OSError:
            return False
    return False


def _real(path: PathLike) -> Path:
    return Path(os.path.realpath(os.path.abspath(os.fspath(path))))


def check_output_path(
    output: PathLike, inputs: Iterable[Optional[PathLike]], file_output: bool = False
) -> None:
    """
    Refuse ``output`` if it is one of ``inputs``, lies inside one or contains one.

    Paths are compared after resolving symbolic links (and, for existing files, by identity, so a
    hard link is the same file); an input that is None is skipped. With ``file_output`` (the
    output is one file, e.g. a parameter file) an existing directory at ``output`` is refused too.
    Raises :class:`OutputPathError`; nothing is touched.
    """
    out = _real(output)
    for inp in inputs:
        if inp is None:
            continue
        src = _real(inp)
        if _same_file(out, src):
            raise OutputPathError(f'output {output} is the input {inp}: refused (input untouched)')
        if src in out.parents:
            raise OutputPathError(
                f'output {output} is inside the input {inp}: refused (input untouched)'
            )
        if out in src.parents:
            raise OutputPathError(
                f'output {output} contains the input {inp}: refused (input untouched)'
            )
    if file_output and out.is_dir():
        raise OutputPathError(
            f'output {output} is an existing directory, not a file: refused (untouched)'
        )


def output_topics(
    config: FeedforwardConfig, namespace: str = '', motor_feedforward: bool = False
) -> List[Tuple[str, topics.Topic]]:
    """Return ``[(absolute name, Topic)]`` of the outputs a replay writes, in row order."""
    out = []
    if config.publish_joint_state:
        out.append((topics.absolute(topics.JOINT_STATE, namespace), topics.JOINT_STATE))
    if config.publish_effort_command:
        out.append((topics.absolute(topics.EFFORT_COMMAND, namespace), topics.EFFORT_COMMAND))
    if motor_feedforward:
        out.append((topics.absolute(MOTOR_FEEDFORWARD, namespace), MOTOR_FEEDFORWARD))
    return out


class OutputWriter:
    """
    Encode and write the outputs of every ``compute()`` to a :class:`BagWriter` (a callable).

    Per published setpoint, as the node publishes: ``NS/legs/feedforward`` (JointState: header
    stamp = setpoint stamp, frame_id = ``base_frame``, name = ``joint_names``, position = l_i [m],
    velocity = dl_i/dt [m/s], effort = Gamma_i [N]) if ``outputs.joint_state``,
    ``NS/legs/effort_command`` (Float64MultiArray, the six forces, one dimension ``legs``) if
    ``outputs.effort_command``, and with ``motor_feedforward`` ``NS/motors/feedforward``
    (JointState: the same header, name = ``actuator.joint_names``, position = motor angles [rad],
    velocity [rad/s], effort = motor torques [N m]). Log time = the setpoint stamp (0 for a
    negative one).
    """

    def __init__(
        self,
        writer: BagWriter,
        config: FeedforwardConfig,
        namespace: str = '',
        motor_feedforward: bool = False,
    ):
        self.writer = writer
        self.config = config
        self.topics = output_topics(config, namespace, motor_feedforward)
        self.bytes = 0

    def __call__(self, outputs: Outputs) -> None:
        """Encode the rows of one ``compute()`` and write them (one row per setpoint)."""
        from stewart_dynamics.tools import cdr

        if not len(outputs):
            return
        r = outputs.result
        p = self.config.params
        st = outputs.stamps
        columns = []
        for name, topic in self.topics:
            if topic is topics.JOINT_STATE:
                data = cdr.encode_joint_state(
                    st, p.base_frame, list(p.joint_names), r.lengths, r.rates, r.forces
                )
            elif topic is topics.EFFORT_COMMAND:
                data = cdr.encode_float64_multi_array(r.forces)
            else:
                data = cdr.encode_joint_state(
                    st,
                    p.base_frame,
                    list(p.actuator_joint_names),
                    r.motor_positions,
                    r.motor_velocities,
                    r.motor_torques,
                )
            self.bytes += sum(map(len, data))
            columns.append((name, data))
        self.writer.write_rows(np.maximum(st, 0), columns)
