"""
The bag side of a live play, without ROS: input records in chunks, the stamps they carry, tallies.

:class:`PlayInput` reads a bag of any shape chunk by chunk (raw CDR, published as recorded) and
tells, per record, the setpoint stamps it carries (vectorised: one stamp per part message, header
stamp + time_from_start per trajectory point, none for a zero-stamp trajectory, which the node
stamps with its "now"). Input names: ``NS/platform/...`` when the bag has them, else the root
names (a bag recorded without a namespace, played to a node in one). :class:`PlayTally` keeps what
was sent and received as arrays (16 bytes per setpoint each way instead of Python objects) and
works out the unanswered, unexpected and duplicate stamps and the latencies at the end. The
player (:mod:`stewart_dynamics.live.player`) publishes; this module decides nothing about DDS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Iterator, List, Sequence, Tuple

import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.bags.base import PathLike
from stewart_dynamics.feedforward import topics

__all__ = ['PlayChunk', 'PlayInput', 'PlayTally']


@dataclass(frozen=True, eq=False)
class PlayChunk:
    """
    A run of input records in log-time order, with the stamps each carries.

    ``names`` (n,) the bag's topic name of each record; ``log_time`` (n,) int64 [ns]; ``data`` n
    CDR payloads (bytes); record ``i`` carries ``stamps[offsets[i]:offsets[i + 1]]`` [ns].
    """

    names: List[str]
    log_time: np.ndarray
    data: List[bytes]
    stamps: np.ndarray
    offsets: np.ndarray

    def __len__(self) -> int:
        return int(self.log_time.shape[0])


class PlayInput:
    """
    The input records of a bag to play (module docstring); use as a context manager.

    ``wanted``: ``{bag topic name: Topic}`` of the inputs found; ``namespace``: the namespace they
    were found in (``''`` or the one asked for); ``total``: their messages from the bag's index (0
    when it has none). Raises :class:`~stewart_dynamics.bags.BagError` for a bad bag.
    """

    def __init__(self, path: PathLike, namespace: str = '', chunk_records: int = 10_000):
        ns = topics.normalize_namespace(namespace)
        names = {topics.absolute(t, ns) for t in topics.INPUTS}
        names |= {topics.absolute(t) for t in topics.INPUTS}
        self.path = path
        self.source = bags.BagSource(path, names, chunk_records=chunk_records)
        try:
            found = self.source.topics
            ours = ns and any(topics.absolute(t, ns) in found for t in topics.INPUTS)
            self.namespace = ns if ours else ''
            self.wanted: Dict[str, topics.Topic] = bags.select_inputs(found, self.namespace, path)
            self.source.wanted = set(self.wanted)
            counts = self.source.message_counts or {}
            self.total = sum(counts.get(n, 0) for n in self.wanted)
            #: Trajectory messages of the bag (each may answer as many setpoints as it has points).
            self.trajectories = sum(
                counts.get(n, 0) for n, t in self.wanted.items() if t is topics.TRAJECTORY
            )
        except BaseException:
            self.source.close()
            raise

    def chunks(self) -> Iterator[PlayChunk]:
        """Yield the records of the inputs with the stamps they carry, chunk by chunk."""
        from stewart_dynamics.bags import cdr

        for chunk in self.source.chunks():
            n = len(chunk)
            counts = np.zeros(n, dtype=np.int64)
            carried: Dict[int, np.ndarray] = {}
            for name, (ty, log_time, data) in chunk.by_topic().items():
                idx = np.flatnonzero(chunk.topic == chunk.topics.index(name))
                b = cdr.decode(ty, data)
                if self.wanted[name].part:
                    counts[idx] = 1
                    carried.update(zip(idx.tolist(), b.stamp.reshape(-1, 1)))
                    continue
                tfs = b.time_from_start
                for k, i in enumerate(idx.tolist()):
                    pts = tfs.values[tfs.offsets[k]:tfs.offsets[k + 1]]
                    if b.stamp[k] != 0:  # a zero stamp: the node stamps it, we cannot know
                        carried[i] = b.stamp[k] + pts
                        counts[i] = pts.size
            offsets = np.zeros(n + 1, dtype=np.int64)
            np.cumsum(counts, out=offsets[1:])
            stamps_ = (
                np.concatenate([carried[i] for i in range(n) if counts[i]])
                if offsets[-1]
                else np.zeros(0, dtype=np.int64)
            )
            yield PlayChunk(
                [chunk.topics[k] for k in chunk.topic.tolist()],
                chunk.log_time,
                [bytes(d) for d in chunk.data],
                stamps_.astype(np.int64),
                offsets,
            )

    def close(self) -> None:
        """Close the bag."""
        self.source.close()

    def __enter__(self) -> 'PlayInput':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class PlayTally:
    """
    Sent and received stamps of a play, as arrays; the report's figures at the end.

    :meth:`sent` takes a chunk's carried stamps with the publish time [ns] of each record (the last
    message of a stamp completes its setpoint); :meth:`received` the header stamps of recorded
    JointStates with their receive times [ns].
    """

    def __init__(self) -> None:
        self._sent: List[Tuple[np.ndarray, np.ndarray]] = []
        self._rx: List[Tuple[np.ndarray, np.ndarray]] = []
        self.messages = 0

    def sent(self, chunk: PlayChunk, published_ns: Sequence[int]) -> None:
        """Note the stamps of ``chunk``'s records, published at ``published_ns`` (n,)."""
        t = np.repeat(np.asarray(published_ns, dtype=np.int64), np.diff(chunk.offsets))
        self._sent.append((chunk.stamps, t))
        self.messages += len(chunk)

    def received(self, stamps_ns: np.ndarray, received_ns: np.ndarray) -> None:
        """Note recorded JointState header stamps and their receive times [ns]."""
        self._rx.append((np.asarray(stamps_ns, np.int64), np.asarray(received_ns, np.int64)))

    @staticmethod
    def _join(parts: List[Tuple[np.ndarray, np.ndarray]]) -> Tuple[np.ndarray, np.ndarray]:
        if not parts:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def results(self) -> Dict[str, object]:
        """
        Return ``sent`` (sorted unique stamps), ``unanswered``, ``unexpected``, ``duplicates``.

        Lists of stamps [ns], sorted; ``latencies_ns``: first receive time minus the last publish
        time of each answered sent stamp, in stamp order.
        """
        st, t = self._join(self._sent)
        order = np.lexsort((np.arange(st.size), st))  # by stamp, then publish order
        st, t = st[order], t[order]
        last = np.ones(st.size, dtype=bool)
        last[:-1] = st[1:] != st[:-1]
        sent, sent_at = st[last], t[last]
        rs, rt = self._join(self._rx)
        order = np.lexsort((np.arange(rs.size), rs))
        rs, rt = rs[order], rt[order]
        first = np.ones(rs.size, dtype=bool)
        first[1:] = rs[1:] != rs[:-1]
        got, got_at = rs[first], rt[first]
        dup = np.unique(rs[~first])
        both, ks, kr = np.intersect1d(sent, got, assume_unique=True, return_indices=True)
        return {
            'sent': sent,
            'unanswered': np.setdiff1d(sent, got, assume_unique=True).tolist(),
            'unexpected': np.setdiff1d(got, sent, assume_unique=True).tolist(),
            'duplicates': dup.tolist(),
            'latencies_ns': got_at[kr] - sent_at[ks],
            'answered': both,
        }
