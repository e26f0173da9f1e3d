"""
Output bags: which output topics of the topic table a bag carries, and its leg outputs as arrays.

* :func:`output_topics`: the output topics among a bag's topics (``NS/legs/feedforward``
  required), their types checked; the comparison reads every one of them.
* :func:`read_feedforward`: ``NS/legs/feedforward`` and ``NS/legs/effort_command`` of a bag as
  a :class:`FeedforwardSeries`, decoded message by message with ``rosbags`` (the reference reader
  beside the vectorised codec; the demo's sizing and the tests).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Sequence

import numpy as np

from stewart_dynamics.bags.base import BagError, BagMessage, PathLike
from stewart_dynamics.bags.source import bag_topics, read_messages
from stewart_dynamics.feedforward import stamps, topics

__all__ = ['FeedforwardSeries', 'output_topics', 'read_feedforward']

#: Every output topic of the topic table (JointState and Float64MultiArray), in table order.
OUTPUTS = topics.OUTPUTS + topics.MOTOR_OUTPUTS


def output_topics(
    found: Dict[str, str], namespace: str = '', where: Any = 'bag'
) -> Dict[str, topics.Topic]:
    """
    Return ``{absolute name: Topic}`` of the output topics among a bag's ``{topic: type}``.

    In table order, ``NS/legs/feedforward`` first (it is required). Raises :class:`BagError`
    (naming ``where``) without it or for an output topic of the wrong type.
    """
    js = topics.absolute(topics.JOINT_STATE, namespace)
    if js not in found:
        raise BagError(
            f'{where}: no {js} topic (bag has {", ".join(sorted(found)) or "no topics"})'
        )
    out = {}
    for t in OUTPUTS:
        name = topics.absolute(t, namespace)
        if name in found:
            if found[name] != t.type:
                raise BagError(f'{where}: topic {name} has type {found[name]}, expected {t.type}')
            out[name] = t
    return out


@dataclass(frozen=True, eq=False)
class FeedforwardSeries:
    """
    An output bag as arrays: ``legs/feedforward`` in log-time order, ``legs/effort_command``.

    ``stamps`` (N,) int64 header stamps [ns]; ``lengths``, ``rates``, ``forces`` (N, 6) [m, m/s,
    N]; ``names`` and ``frame_ids`` per message; ``log_times`` (N,) [ns]. ``effort_commands``
    (M, 6) [N] in message order with their ``effort_log_times`` (M,) [ns].
    """

    stamps: np.ndarray
    lengths: np.ndarray
    rates: np.ndarray
    forces: np.ndarray
    names: list
    frame_ids: list
    log_times: np.ndarray
    effort_commands: np.ndarray
    effort_log_times: np.ndarray

    def __len__(self) -> int:
        return int(self.stamps.shape[0])


def _six(values: Any, what: str, stamp_ns: int) -> List[float]:
    v = [float(x) for x in values]
    if len(v) != 6:
        raise BagError(
            f'{what} at stamp {stamps.format_ns(stamp_ns)} has {len(v)} values, expected 6'
        )
    return v


def _series(
    joint_states: Sequence[BagMessage], efforts: Sequence[BagMessage]
) -> FeedforwardSeries:
    st, lengths, rates, forces, names, frames, logs = [], [], [], [], [], [], []
    for bm in joint_states:
        m = bm.msg
        s = stamps.to_ns(m.header.stamp)
        st.append(s)
        lengths.append(_six(m.position, 'JointState.position', s))
        rates.append(_six(m.velocity, 'JointState.velocity', s))
        forces.append(_six(m.effort, 'JointState.effort', s))
        names.append(tuple(m.name))
        frames.append(m.header.frame_id)
        logs.append(bm.log_time)
    efforts_ = [_six(bm.msg.data, 'effort_command', bm.log_time) for bm in efforts]
    return FeedforwardSeries(
        stamps=np.array(st, dtype=np.int64),
        lengths=np.array(lengths, dtype=float).reshape(-1, 6),
        rates=np.array(rates, dtype=float).reshape(-1, 6),
        forces=np.array(forces, dtype=float).reshape(-1, 6),
        names=names,
        frame_ids=frames,
        log_times=np.array(logs, dtype=np.int64),
        effort_commands=np.array(efforts_, dtype=float).reshape(-1, 6),
        effort_log_times=np.array([bm.log_time for bm in efforts], dtype=np.int64),
    )


def read_feedforward(path: PathLike, namespace: str = '') -> FeedforwardSeries:
    """
    Read ``legs/feedforward`` (required) and ``legs/effort_command`` (optional) of a bag.

    A JointState without six positions, velocities and efforts, or an effort command without six
    values, raises :class:`BagError`.
    """
    js_name = topics.absolute(topics.JOINT_STATE, namespace)
    wanted = [n for n in output_topics(bag_topics(path), namespace, path)
              if n in (js_name, topics.absolute(topics.EFFORT_COMMAND, namespace))]
    js, ef = [], []
    for m in read_messages(path, wanted):
        (js if m.topic == js_name else ef).append(m)
    return _series(js, ef)
