"""
The comparison of two output bags in bounded memory: a merge by stamp over two sorted streams.

:func:`compare_bags` reads ``NS/legs/feedforward`` and ``NS/legs/effort_command`` of both bags
chunk by chunk (:class:`~stewart_dynamics.bags.BagSource`, the vectorised codec) and merges
the two JointState streams by header stamp, so that two one-hour bags compare without either being
held in memory. It decides exactly as
:func:`~stewart_dynamics.offline.compare.compare_feedforward` on the whole bags (a test keeps them
equal): the same duplicates, missing stamps, first name and frame problems, mismatch count and
worst element. A bag whose stamps go back (not written in stamp order, which replay and play
recordings are) is compared in memory instead.
"""

from __future__ import annotations

import math
from typing import Any, Iterator, List, Optional, Tuple

import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.bags.container import PathLike
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.stamps import format_ns
from stewart_dynamics.offline.compare import (
    compare_feedforward,
    CompareResult,
    FIELDS,
    MISSING_KEPT,
    Tally,
)

__all__ = ['compare_bags', 'output_names']


class _Unsorted(Exception):
    """A JointState stamp older than the one before it (internal: compare in memory)."""


def output_names(path: PathLike, namespace: str = '') -> Tuple[str, Optional[str]]:
    """
    Return the absolute names of ``NS/legs/feedforward`` and (if present) the effort topic.

    Raises :class:`~stewart_dynamics.bags.BagError` when the bag has no JointState topic
    there or a topic of the wrong type.
    """
    found = bags.bag_topics(path)
    js = topics.absolute(topics.JOINT_STATE, namespace)
    ef = topics.absolute(topics.EFFORT_COMMAND, namespace)
    if js not in found:
        raise bags.BagError(
            f'{path}: no {js} topic (bag has {", ".join(sorted(found)) or "no topics"})'
        )
    for name, t in ((js, topics.JOINT_STATE), (ef, topics.EFFORT_COMMAND)):
        if name in found and found[name] != t.type:
            raise bags.BagError(f'{path}: topic {name} has type {found[name]}, expected {t.type}')
    return js, (ef if ef in found else None)


def _six(r: Any, what: str, stamps_ns: Any) -> np.ndarray:
    try:
        return r.to_dense(6)
    except ValueError:
        bad = int(np.flatnonzero(r.lengths != 6)[0])
        where = f'stamp {format_ns(int(stamps_ns[bad]))}' if stamps_ns is not None else bad
        raise bags.BagError(
            f'{what} at {where} has {int(r.lengths[bad])} values, expected 6'
        ) from None


class _Stream:
    """One output bag read chunk by chunk: JointState rows and effort rows, buffered."""

    def __init__(self, path: PathLike, namespace: str, chunk_records: int):
        from stewart_dynamics.bags import cdr

        self.cdr = cdr
        self.js_name, self.ef_name = output_names(path, namespace)
        wanted = [self.js_name] + ([self.ef_name] if self.ef_name else [])
        self.source = bags.BagSource(path, wanted, chunk_records=chunk_records)
        self.chunks: Iterator[bags.RecordChunk] = self.source.chunks()
        self.done = False
        self.js: List[Tuple[np.ndarray, ...]] = []
        self.ef: List[np.ndarray] = []
        self.last = -math.inf
        self.n_js = self.n_ef = 0

    def more(self) -> None:
        """Read the next chunk into the buffers (or note the end)."""
        chunk = next(self.chunks, None)
        if chunk is None:
            self.done = True
            return
        for name, (ty, _, data) in chunk.by_topic().items():
            b = self.cdr.decode(ty, data)
            if name == self.js_name:
                st = b.stamp
                if st.size and (st[0] < self.last or bool((np.diff(st) < 0).any())):
                    raise _Unsorted
                if st.size:
                    self.last = int(st[-1])
                rows = (
                    st,
                    _six(b.position, 'JointState.position', st),
                    _six(b.velocity, 'JointState.velocity', st),
                    _six(b.effort, 'JointState.effort', st),
                    b.name,
                    b.frame_id,
                )
                self.js.append(rows)
                self.n_js += st.size
            else:
                self.ef.append(_six(b.data, 'effort_command', None))
                self.n_ef += len(b)

    def limit(self) -> float:
        """Return the stamp below which every buffered row is final (+inf at the end)."""
        if self.done:
            return math.inf
        return self.js[-1][0][-1] if self.js and self.js[-1][0].size else -math.inf

    def take_js(self, below: float) -> Optional[Tuple[np.ndarray, ...]]:
        """Remove and return the buffered JointState rows with stamps below ``below``."""
        if not self.js:
            return None
        cols = [np.concatenate([c[k] for c in self.js]) for k in range(6)]
        cut = int(np.searchsorted(cols[0], below, side='left')) if below != math.inf else len(
            cols[0]
        )
        rest = tuple(c[cut:] for c in cols)
        self.js = [rest] if rest[0].size else []
        return tuple(c[:cut] for c in cols) if cut else None

    def take_ef(self, n: int) -> np.ndarray:
        """Remove and return the first ``n`` buffered effort rows."""
        rows = np.concatenate(self.ef) if self.ef else np.zeros((0, 6))
        self.ef = [rows[n:]] if rows.shape[0] > n else []
        return rows[:n]

    def ef_buffered(self) -> int:
        return sum(x.shape[0] for x in self.ef)

    def close(self) -> None:
        self.source.close()


class _Merge:
    """The state of the comparison while both streams are merged (see the module docstring)."""

    def __init__(self, rtol: float, atol: float):
        self.tallies = {field: Tally(rtol, atol) for _, field in FIELDS}
        self.effort = Tally(rtol, atol)
        self.problems: List[str] = []
        self.dups = {'A': [0, None], 'B': [0, None]}
        self.missing = {'A': [0, []], 'B': [0, []]}  # stamps of the other bag missing here
        self.common = 0
        self.names_done = self.frames_done = False

    def _dedupe(self, name: str, seg: Tuple[np.ndarray, ...]) -> Tuple[np.ndarray, ...]:
        st = seg[0]
        last = np.ones(st.size, dtype=bool)
        last[:-1] = st[1:] != st[:-1]
        if not last.all():
            starts = np.ones(st.size, dtype=bool)
            starts[1:] = st[1:] != st[:-1]
            runs = np.diff(np.flatnonzero(np.append(starts, True)))
            d = self.dups[name]
            d[0] += int((runs > 1).sum())
            if d[1] is None:
                d[1] = int(st[starts][runs > 1][0])
        return tuple(c[last] for c in seg)

    def _missing(self, name: str, stamps_ns: np.ndarray) -> None:
        m = self.missing[name]
        m[0] += int(stamps_ns.size)
        room = MISSING_KEPT - len(m[1])
        if room > 0:
            m[1].extend(stamps_ns[:room].tolist())

    def step(self, a: Optional[Tuple[np.ndarray, ...]], b: Optional[Tuple[np.ndarray, ...]]):
        """Compare two segments holding every row of their stamps (sorted, final)."""
        empty = (np.zeros(0, np.int64),) + (np.zeros((0, 6)),) * 3 + (np.zeros(0, object),) * 2
        a = self._dedupe('A', a) if a is not None else empty
        b = self._dedupe('B', b) if b is not None else empty
        common, ka, kb = np.intersect1d(a[0], b[0], assume_unique=True, return_indices=True)
        self._missing('B', np.setdiff1d(a[0], common, assume_unique=True))
        self._missing('A', np.setdiff1d(b[0], common, assume_unique=True))
        offset = self.common
        self.common += int(common.size)
        if not common.size:
            return
        labels = (  # (column, flag: reported once, text of the first difference)
            (4, 'names_done', lambda at, x, y: f'joint names differ at {at}: {list(x)} vs '
                                               f'{list(y)}'),
            (5, 'frames_done', lambda at, x, y: f"frame_id differs at {at}: '{x}' vs '{y}'"),
        )
        for col, flag, text in labels:
            diff = [] if getattr(self, flag) else np.flatnonzero(a[col][ka] != b[col][kb])
            if len(diff):
                k = int(diff[0])
                at = format_ns(int(common[k]))
                self.problems.append(text(at, a[col][ka[k]], b[col][kb[k]]))
                setattr(self, flag, True)
        for col, (_, field) in enumerate(FIELDS, start=1):
            self.tallies[field].check(field, a[col][ka], b[col][kb], common, offset)


def _merge(sa: _Stream, sb: _Stream, rtol: float, atol: float) -> CompareResult:
    m = _Merge(rtol, atol)
    ef_done = 0
    while True:
        la, lb = sa.limit(), sb.limit()
        lim = min(la, lb)
        seg_a, seg_b = sa.take_js(lim), sb.take_js(lim)
        if seg_a is not None or seg_b is not None:
            m.step(seg_a, seg_b)
        k = min(sa.ef_buffered(), sb.ef_buffered())
        if k:
            m.effort.check('effort_command', sa.take_ef(k), sb.take_ef(k), None, ef_done)
            ef_done += k
        if lim == math.inf:
            break
        (sa if la <= lb else sb).more()
    problems = []
    for name in ('A', 'B'):
        n, first = m.dups[name]
        if n:
            problems.append(f'{name} has {n} duplicate stamp(s), first {format_ns(first)}')
    problems += m.problems
    tallies = [m.tallies[field] for _, field in FIELDS]
    if sa.n_ef and sb.n_ef:
        if sa.n_ef != sb.n_ef:
            problems.append(f'effort_command count differs: {sa.n_ef} vs {sb.n_ef}')
        else:
            tallies.append(m.effort)
    mismatches, worst = Tally.combine(tallies)
    return CompareResult(
        sa.n_js, sb.n_js, m.common, m.missing['A'][1], m.missing['B'][1], problems, mismatches,
        worst, n_missing_in_a=m.missing['A'][0], n_missing_in_b=m.missing['B'][0],
    )  # fmt: skip


def compare_bags(
    path_a: PathLike,
    path_b: PathLike,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    namespace: str = '',
    chunk_records: int = 10_000,
) -> CompareResult:
    """
    Compare the outputs of two bags by stamp (B is the reference for ``rtol``), in bounded memory.

    Reads ``NS/legs/feedforward`` (required) and ``NS/legs/effort_command`` (optional) of both
    bags, of any shape, ``chunk_records`` records at a time. Raises
    :class:`~stewart_dynamics.bags.BagError` for a bad bag.
    """
    ns = topics.normalize_namespace(namespace)
    sa = _Stream(path_a, ns, chunk_records)
    try:
        sb = _Stream(path_b, ns, chunk_records)
        try:
            return _merge(sa, sb, rtol, atol)
        except _Unsorted:
            pass
        finally:
            sb.close()
    finally:
        sa.close()
    return compare_feedforward(
        bags.read_feedforward(path_a, ns), bags.read_feedforward(path_b, ns), rtol, atol
    )
