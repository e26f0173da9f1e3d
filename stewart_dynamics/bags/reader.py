"""
Reading setpoints and outputs from bags, by the topic table (no ROS import).

* :func:`input_topics` checks which of the node's four inputs a bag carries (the three setpoint
  topics, the trajectory topic or both) and their types; the replay and the player feed every
  message of those topics, as recorded, to the pipeline or to the node.
* :func:`read_setpoints` reads the setpoints of a well-formed bag as one
  :class:`~stewart_dynamics.feedforward.setpoints.SetpointBatch` (the plot and the tests): every
  stamp must be complete and unique, else :class:`BagError`.
* :func:`read_feedforward` reads an output bag (``legs/feedforward``, ``legs/effort_command``) as a
  :class:`FeedforwardSeries`.

Setpoint values are read by the pipeline's own readers
(:func:`~stewart_dynamics.feedforward.setpoints.part_values`,
:func:`~stewart_dynamics.feedforward.setpoints.trajectory_setpoints`), stamps by the one stamp
codec. Topic names are absolute in ``namespace`` (``''``: the root namespace).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Sequence

import numpy as np

from stewart_dynamics.bags.container import BagError, BagMessage, PathLike
from stewart_dynamics.bags.source import bag_topics, read_messages
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.reasons import SetpointRejected
from stewart_dynamics.feedforward.setpoints import (
    part_values,
    PARTS,
    Setpoint,
    SetpointBatch,
    trajectory_setpoints,
)

__all__ = [
    'input_topics',
    'select_inputs',
    'read_setpoints',
    'pair_setpoints',
    'FeedforwardSeries',
    'feedforward_arrays',
    'read_feedforward',
]


def _names(table: Sequence[topics.Topic], namespace: str) -> str:
    return ', '.join(topics.absolute(t, namespace) for t in table)


def _check_types(path: PathLike, found: Dict[str, str], wanted: Dict[str, topics.Topic]) -> None:
    for name, topic in wanted.items():
        if found[name] != topic.type:
            raise BagError(
                f'{path}: topic {name} has type {found[name] or "<no schema>"}, '
                f'expected {topic.type}'
            )


def input_topics(path: PathLike, namespace: str = '') -> Dict[str, topics.Topic]:
    """
    Return ``{absolute name: Topic}`` of the node's inputs that the bag ``path`` carries.

    The three setpoint topics go together (a bag with only some of them is refused); the
    trajectory topic may come alone or with them. Raises :class:`BagError` for a missing or
    damaged bag, a bag without any input topic and a topic of the wrong type.
    """
    return select_inputs(bag_topics(path), namespace, path)


def select_inputs(
    found: Dict[str, str], namespace: str = '', where: Any = 'bag'
) -> Dict[str, topics.Topic]:
    """
    Return ``{absolute name: Topic}`` of the inputs among a bag's ``{topic: type}``, as above.

    ``where`` names the bag in the errors. Topics outside ``namespace`` are ignored.
    """
    parts = {topics.absolute(t, namespace): t for t in topics.SETPOINT_PARTS}
    have = [name for name in parts if name in found]
    if have and len(have) < len(parts):
        missing = [name for name in parts if name not in found]
        raise BagError(
            f'{where}: setpoint topic(s) {", ".join(missing)} missing (bag has {", ".join(have)})'
        )
    wanted = dict(parts) if have else {}
    trajectory = topics.absolute(topics.TRAJECTORY, namespace)
    if trajectory in found:
        wanted[trajectory] = topics.TRAJECTORY
    if not wanted:
        raise BagError(
            f'{where}: no setpoint topics (need {_names(topics.SETPOINT_PARTS, namespace)} or '
            f'{trajectory}; bag has {", ".join(sorted(found)) or "no topics"})'
        )
    _check_types(where, found, wanted)
    return wanted


def pair_setpoints(
    poses: Sequence[BagMessage], twists: Sequence[BagMessage], accels: Sequence[BagMessage]
) -> List[Setpoint]:
    """
    Join PoseStamped / TwistStamped / AccelStamped bag messages by ``header.stamp``.

    Every stamp must occur exactly once on each topic; otherwise :class:`BagError` names the first
    duplicate or unpaired stamp (and how many there are). Returns the setpoints sorted by stamp.
    """
    tables = []
    for part, msgs in zip(PARTS, (poses, twists, accels)):
        table: Dict[int, Any] = {}
        for m in msgs:
            s = stamps.to_ns(m.msg.header.stamp)
            if s in table:
                raise BagError(f'duplicate {part} setpoint at stamp {stamps.format_ns(s)}')
            table[s] = m.msg
        tables.append(table)
    all_stamps = set().union(*tables)
    unpaired = sorted(s for s in all_stamps if not all(s in t for t in tables))
    if unpaired:
        s = unpaired[0]
        have = [n for n, t in zip(PARTS, tables) if s in t]
        missing = [n for n, t in zip(PARTS, tables) if s not in t]
        raise BagError(
            f'{len(unpaired)} unpaired setpoint stamp(s); first at {stamps.format_ns(s)} has '
            f'{"+".join(have)} but no {"+".join(missing)}'
        )
    out = []
    for s in sorted(all_stamps):
        msgs = [t[s] for t in tables]
        values = sum((part_values(p, m) for p, m in zip(PARTS, msgs)), ())
        out.append(Setpoint(s, values, tuple(m.header.frame_id for m in msgs)))
    return out


def _trajectory_points(msgs: Sequence[BagMessage]) -> List[Setpoint]:
    out = []
    for bm in msgs:
        start = stamps.to_ns(bm.msg.header.stamp) or bm.log_time  # zero stamp: "now"
        for stamp_ns, item in trajectory_setpoints(bm.msg, start):
            if isinstance(item, SetpointRejected):
                raise BagError(f'trajectory setpoint at stamp {stamp_ns} ns: {item.detail}')
            out.append(item)
    return out


def read_setpoints(path: PathLike, namespace: str = '') -> SetpointBatch:
    """
    Read every setpoint of a well-formed bag, sorted by stamp, as one batch.

    The three setpoint topics are joined by stamp (:func:`pair_setpoints`), trajectory points are
    at ``header.stamp + time_from_start`` (a zero header stamp counts from the log time, as the
    node counts from "now"). Raises :class:`BagError` for anything :func:`input_topics` refuses, an
    unpaired, duplicate or malformed setpoint and a bag whose input topics hold no message. The
    batch's ``frame_id`` is the first setpoint's header frame id. Values are as recorded, unchecked
    (the pipeline checks them).
    """
    wanted = input_topics(path, namespace)
    by_topic: Dict[str, List[BagMessage]] = {name: [] for name in wanted}
    for m in read_messages(path, wanted):
        by_topic[m.topic].append(m)
    setpoints: List[Setpoint] = []
    parts = [topics.absolute(t, namespace) for t in topics.SETPOINT_PARTS]
    if parts[0] in wanted:
        setpoints += pair_setpoints(*(by_topic[name] for name in parts))
    trajectory = topics.absolute(topics.TRAJECTORY, namespace)
    if trajectory in wanted:
        setpoints += _trajectory_points(by_topic[trajectory])
    if not setpoints:
        raise BagError(f'{path}: the setpoint topics hold no messages')
    setpoints.sort(key=lambda sp: sp.stamp_ns)
    for a, b in zip(setpoints, setpoints[1:]):
        if a.stamp_ns == b.stamp_ns:
            raise BagError(f'{path}: two setpoints at stamp {stamps.format_ns(a.stamp_ns)}')
    return SetpointBatch.from_setpoints(setpoints, setpoints[0].frame_ids[0])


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


def feedforward_arrays(
    joint_states: Sequence[BagMessage], efforts: Sequence[BagMessage]
) -> FeedforwardSeries:
    """
    Convert decoded output messages (in log-time order) to a :class:`FeedforwardSeries`.

    A JointState without six positions, velocities and efforts, or an effort command without six
    values, raises :class:`BagError`.
    """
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
    """Read ``legs/feedforward`` (required) and ``legs/effort_command`` (optional) of a bag."""
    found = bag_topics(path)
    js_name = topics.absolute(topics.JOINT_STATE, namespace)
    ef_name = topics.absolute(topics.EFFORT_COMMAND, namespace)
    if js_name not in found:
        raise BagError(
            f'{path}: no {js_name} topic (bag has {", ".join(sorted(found)) or "no topics"})'
        )
    wanted = {js_name: topics.JOINT_STATE}
    if ef_name in found:
        wanted[ef_name] = topics.EFFORT_COMMAND
    _check_types(path, found, wanted)
    js, ef = [], []
    for m in read_messages(path, wanted):
        (js if m.topic == js_name else ef).append(m)
    return feedforward_arrays(js, ef)
