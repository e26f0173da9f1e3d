"""
The pipeline's batched feed: runs of part messages that complete one setpoint each, in a row.

Pure NumPy, no ROS import. A stream of part messages (pose, twist, accel) is, in the common case,
*regular*: the three parts of each stamp come one after the other (in any order), the stamps
increase from one setpoint to the next, nothing is repeated and no partial setpoint waits long.
For such a run the synchroniser and the stamp order decide nothing but "complete, accept": each
triple becomes one setpoint, no refusal, no drop. :func:`regular_runs` finds those runs over many
messages at once so that :meth:`~stewart_dynamics.feedforward.pipeline.FeedforwardPipeline.
add_parts` can queue them as one :class:`SetpointBlock` and give every other message to the
per-message path (``add_part``), which decides exactly as before.

A triple starting at message ``i`` is regular when messages ``i, i+1, i+2``:

* carry the same stamp and three different parts;
* arrive within ``sync.timeout`` of the first of them (``now[i+1] - now[i]`` and ``now[i+2] -
  now[i]`` at most the timeout: the synchroniser's expiry runs before each part is added and
  drops a partial that waited longer).

A run is a chain of regular triples at ``i, i+3, i+6, ...`` with strictly increasing stamps. The
caller also needs, before the first triple of a run: no partial setpoint pending and a first stamp
newer than the synchroniser's last completed stamp and the stamp order's last stamp (else the
per-message path refuses or drops, and takes over). Inside a run both hold by construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Sequence, Tuple, Union

import numpy as np

from stewart_dynamics.feedforward.setpoints import Setpoint, WIDTH

__all__ = ['SetpointBlock', 'regular_triples', 'regular_runs', 'stack_queue']


@dataclass(frozen=True, eq=False)
class SetpointBlock:
    """
    K complete setpoints queued at once: stamps, the 19 numbers, the frame ids of their parts.

    ``stamps`` (K,) int64 [ns], strictly increasing; ``values`` (K, 19) float64 in
    :data:`~stewart_dynamics.feedforward.setpoints.LAYOUT` order; ``frame_ids`` (K, 3) object
    (pose, twist, accel header frame ids).
    """

    stamps: np.ndarray
    values: np.ndarray
    frame_ids: np.ndarray

    def __len__(self) -> int:
        return int(self.stamps.shape[0])


def regular_triples(
    parts: np.ndarray, stamps: np.ndarray, now: np.ndarray, timeout_ns: int
) -> np.ndarray:
    """
    Return (N,) bool: the three messages starting at ``i`` complete one setpoint in a row.

    ``parts`` (N,) int part index (0 pose, 1 twist, 2 accel); ``stamps`` (N,) int64 header stamps
    [ns]; ``now`` (N,) int64 receive times [ns]; ``timeout_ns``: ``sync.timeout``. The last two
    positions are always False.
    """
    parts = np.asarray(parts)
    stamps = np.asarray(stamps, dtype=np.int64)
    now = np.asarray(now, dtype=np.int64)
    n = parts.shape[0]
    out = np.zeros(n, dtype=bool)
    if n < 3:
        return out
    bits = np.left_shift(1, parts.astype(np.int64))
    m = n - 2
    out[:m] = (
        (stamps[:m] == stamps[1:m + 1])
        & (stamps[:m] == stamps[2:])
        & ((bits[:m] | bits[1:m + 1] | bits[2:]) == 7)
        & (now[1:m + 1] - now[:m] <= timeout_ns)
        & (now[2:] - now[:m] <= timeout_ns)
    )
    return out


def regular_runs(
    parts: np.ndarray, stamps: np.ndarray, now: np.ndarray, timeout_ns: int
) -> np.ndarray:
    """
    Return (N,) int64: how many regular triples chain from message ``i`` (0: none starts there).

    ``runs[i] = k`` means the triples at ``i, i+3, ..., i+3(k-1)`` are regular (see
    :func:`regular_triples`) with strictly increasing stamps, and the chain stops there.
    """
    reg = regular_triples(parts, stamps, now, timeout_ns)
    stamps = np.asarray(stamps, dtype=np.int64)
    n = reg.shape[0]
    runs = np.zeros(n, dtype=np.int64)
    for r in range(3):
        idx = np.arange(r, n, 3)
        ok = reg[idx]
        if not ok.any():
            continue
        # link j -> j + 1 of this residue class: both regular and the stamp increases
        link = np.zeros(idx.shape[0], dtype=bool)
        link[:-1] = ok[:-1] & ok[1:] & (stamps[idx[1:]] > stamps[idx[:-1]])
        # run length from j = distance to the first j' >= j without a link, plus one
        pos = np.arange(idx.shape[0])
        stop = np.where(~link, pos, idx.shape[0])
        first_stop = np.minimum.accumulate(stop[::-1])[::-1]
        runs[idx] = np.where(ok, first_stop - pos + 1, 0)
    return runs


def stack_queue(
    queue: Sequence[Union[Setpoint, SetpointBlock]]
) -> Tuple[np.ndarray, np.ndarray, List[Tuple[str, ...]]]:
    """Return the stamps (N,), values (N, 19) and frame ids of queued setpoints and blocks."""
    if len(queue) == 1 and isinstance(queue[0], SetpointBlock):
        b = queue[0]
        return b.stamps, b.values, list(map(tuple, b.frame_ids.tolist()))
    st: List[np.ndarray] = []
    vals: List[np.ndarray] = []
    frames: List[Tuple[str, ...]] = []
    singles: List[Setpoint] = []

    def flush() -> None:
        if singles:
            st.append(np.fromiter((s.stamp_ns for s in singles), np.int64, len(singles)))
            vals.append(np.array([s.values for s in singles], dtype=float).reshape(-1, WIDTH))
            frames.extend(s.frame_ids for s in singles)
            singles.clear()

    for item in queue:
        if isinstance(item, SetpointBlock):
            flush()
            st.append(item.stamps)
            vals.append(item.values)
            frames.extend(map(tuple, item.frame_ids.tolist()))
        else:
            singles.append(item)
    flush()
    return np.concatenate(st), np.concatenate(vals), frames
