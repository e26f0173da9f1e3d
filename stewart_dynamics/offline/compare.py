"""
The comparison of two output bags, stamp by stamp, in bounded memory (pure NumPy over the codec).

A value ``a`` of A matches ``b`` of B when ``|a - b| <= atol + rtol |b|`` (B is the reference).
:func:`compare_bags` covers every output topic of the topic table
(:mod:`stewart_dynamics.feedforward.topics`) that both bags carry: the JointState topics
(``NS/legs/feedforward``, required, and ``NS/motors/feedforward``) are merged by header stamp
(position, velocity, effort; joint names, frame id), the Float64MultiArray topics
(``NS/legs/effort_command``, ``NS/motors/effort_command``, ``NS/motors/current_command``: no
stamp) are compared in message order. Both bags are read chunk by chunk
(:class:`~stewart_dynamics.bags.BagSource`, the vectorised codec) and merged as two sorted
streams, so that two one-hour bags compare without either being held in memory. A bag whose
stamps go back (not written in stamp order, which replay and play recordings are) is read whole
and sorted by stamp (stable: of duplicate stamps the last in log order counts), then merged the
same way: small bags and unsorted ones go through the same merge.
"""

from __future__ import annotations

from dataclasses import dataclass, field as dc_field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.bags.base import PathLike, Unsorted
from stewart_dynamics.bags.outputs import output_topics, OutputStream
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.stamps import format_ns

__all__ = ['CompareResult', 'compare_bags', 'format_compare', 'Tally', 'FIELDS']

#: (FeedforwardSeries attribute, JointState field) of the values compared, in report order.
FIELDS = (('lengths', 'position'), ('rates', 'velocity'), ('forces', 'effort'))
#: Missing stamps kept in a :class:`CompareResult` per side (all are counted).
MISSING_KEPT = 1000


@dataclass
class CompareResult:
    """
    The outcome of :func:`compare_bags`; ``ok`` when nothing differs.

    ``n_a``, ``n_b``: ``legs/feedforward`` messages; ``common``: their stamps in both;
    ``missing_in_a`` / ``missing_in_b``: sorted stamps [ns] of one bag only (the first
    :data:`MISSING_KEPT` of them; ``n_missing_in_a`` / ``n_missing_in_b`` count them all);
    ``problems``: duplicate stamps, names, frames, message counts, and the missing stamps of the
    other JointState topics, in words; ``mismatches``: values out of tolerance over every
    compared topic; ``worst``: the element with the largest error relative to its tolerance
    (field, stamp, index, leg, a, b, error, ratio) or ``None``; ``compared``: the relative names
    of the output topics compared besides ``legs/feedforward``; ``one_sided``: ``{relative name:
    'A' or 'B'}`` of output topics only one bag carries (not compared, not a mismatch).
    """

    n_a: int
    n_b: int
    common: int
    missing_in_a: List[int]
    missing_in_b: List[int]
    problems: List[str]
    mismatches: int
    worst: Optional[Dict]
    n_missing_in_a: Optional[int] = None
    n_missing_in_b: Optional[int] = None
    compared: List[str] = dc_field(default_factory=list)
    one_sided: Dict[str, str] = dc_field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.n_missing_in_a is None:
            self.n_missing_in_a = len(self.missing_in_a)
        if self.n_missing_in_b is None:
            self.n_missing_in_b = len(self.missing_in_b)

    @property
    def ok(self) -> bool:
        """Tell whether the two bags agree: same stamps once each, every value in tolerance."""
        return not (self.missing_in_a or self.missing_in_b or self.problems or self.mismatches)


class Tally:
    """
    Values out of tolerance and the worst of them, over the compared fields, block by block.

    The ratio of an element is ``|a - b| / (atol + rtol |b|)`` (0 for equal values, infinite for a
    non-finite difference or a difference with a zero tolerance); the worst is the first element
    of largest ratio, in the order the blocks are checked.
    """

    def __init__(self, rtol: float, atol: float):
        self.rtol, self.atol = rtol, atol
        self.mismatches = 0
        self.worst: Optional[Dict] = None

    def check(
        self,
        field: str,
        xa: np.ndarray,
        xb: np.ndarray,
        stamps_ns: Optional[Sequence[int]],
        offset: int = 0,
    ) -> None:
        """Count the elements of (k, 6) ``xa`` vs ``xb`` out of tolerance; rows ``offset`` + r."""
        if xa.size == 0:
            return
        err = np.abs(xa - xb)
        tol = self.atol + self.rtol * np.abs(xb)
        with np.errstate(invalid='ignore', divide='ignore'):
            ratio = np.where(np.isfinite(err), err / tol, np.inf)
        ratio[err == 0] = 0.0  # equal values, also with a zero tolerance (0/0)
        self.mismatches += int((~(err <= tol)).sum())
        r, c = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if self.worst is None or ratio[r, c] > self.worst['ratio']:
            self.worst = {
                'field': field,
                'stamp': int(stamps_ns[r]) if stamps_ns is not None else None,
                'index': offset + int(r),
                'leg': int(c) + 1,
                'a': float(xa[r, c]),
                'b': float(xb[r, c]),
                'error': float(err[r, c]),
                'ratio': float(ratio[r, c]),
            }

    @staticmethod
    def combine(tallies: Sequence['Tally']) -> Tuple[int, Optional[Dict]]:
        """Return the total mismatches and the worst of tallies checked one after the other."""
        worst: Optional[Dict] = None
        for t in tallies:
            if t.worst is not None and (worst is None or t.worst['ratio'] > worst['ratio']):
                worst = t.worst
        return sum(t.mismatches for t in tallies), worst


class _Merge:
    """The comparison of one JointState topic while both streams are merged by stamp."""

    def __init__(self, tally: Tally, label: str):
        self.tally = tally
        self.label = label  # '' for legs/feedforward, else 'motors/feedforward' (fields, words)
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
        if a is None and b is None:
            return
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
                self.problems.append(self._words(text(at, a[col][ka[k]], b[col][kb[k]])))
                setattr(self, flag, True)
        for col, (_, field) in enumerate(FIELDS, start=1):
            name = f'{self.label} {field}' if self.label else field
            self.tally.check(name, a[col][ka], b[col][kb], common, offset)

    def _words(self, text: str) -> str:
        return f'{self.label}: {text}' if self.label else text

    def report(self) -> List[str]:
        """Return the duplicates (and, but for legs/feedforward, missing stamps) in words."""
        out = []
        for name in ('A', 'B'):
            n, first = self.dups[name]
            if n:
                out.append(self._words(
                    f'{name} has {n} duplicate stamp(s), first {format_ns(first)}'
                ))
        if self.label:
            for name in ('B', 'A'):
                n, miss = self.missing[name]
                if n:
                    out.append(self._words(
                        f'{n} stamp(s) missing in {name}, first {format_ns(miss[0])}'
                    ))
        return out + self.problems


def _relative(name: str, namespace: str) -> str:
    return name[len(namespace) + 1:]


def _merge(
    sa: OutputStream,
    sb: OutputStream,
    names: Sequence[str],
    namespace: str,
    rtol: float,
    atol: float,
) -> CompareResult:
    js = [n for n in names if n in sa.joint_states]
    arrays = [n for n in names if n not in sa.joint_states]
    merges = {
        n: _Merge(Tally(rtol, atol), '' if k == 0 else _relative(n, namespace))
        for k, n in enumerate(js)
    }
    in_order = {n: Tally(rtol, atol) for n in arrays}
    done = {n: 0 for n in arrays}
    while True:
        for n in js:
            lim = min(sa.limit(n), sb.limit(n))
            merges[n].step(sa.take(n, lim), sb.take(n, lim))
        for n in arrays:
            k = min(sa.buffered(n), sb.buffered(n))
            if k:
                in_order[n].check(
                    _relative(n, namespace).replace('legs/', ''),
                    sa.take_rows(n, k), sb.take_rows(n, k), None, done[n],
                )
                done[n] += k
        if sa.done and sb.done:
            break
        (sa if not sa.done and (sb.done or sa.key() <= sb.key()) else sb).more()
    problems: List[str] = []
    for n in js:
        problems += merges[n].report()
    tallies = [merges[n].tally for n in js]
    for n in arrays:
        rel = _relative(n, namespace).replace('legs/', '')
        if sa.count[n] and sb.count[n]:
            if sa.count[n] != sb.count[n]:
                problems.append(f'{rel} count differs: {sa.count[n]} vs {sb.count[n]}')
            else:
                tallies.append(in_order[n])
    mismatches, worst = Tally.combine(tallies)
    legs = merges[js[0]]
    return CompareResult(
        sa.count[js[0]], sb.count[js[0]], legs.common, legs.missing['A'][1],
        legs.missing['B'][1], problems, mismatches, worst, legs.missing['A'][0],
        legs.missing['B'][0], [_relative(n, namespace) for n in names[1:]],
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

    Every output topic both bags carry (module docstring), of bags of any shape, read
    ``chunk_records`` records at a time; ``NS/legs/feedforward`` is required. Raises
    :class:`~stewart_dynamics.bags.BagError` for a bad bag.
    """
    ns = topics.normalize_namespace(namespace)
    found = [output_topics(bags.bag_topics(p), ns, p) for p in (path_a, path_b)]
    names = [n for n in found[0] if n in found[1]]  # table order: legs/feedforward first
    wanted = {n: found[0][n] for n in names}
    one_sided = {
        _relative(n, ns): side for side, mine, other in (('A', *found), ('B', *found[::-1]))
        for n in mine if n not in other
    }  # fmt: skip
    for whole in (False, True):
        sa = OutputStream(path_a, wanted, chunk_records, whole)
        try:
            sb = OutputStream(path_b, wanted, chunk_records, whole)
            try:
                res = _merge(sa, sb, names, ns, rtol, atol)
                res.one_sided = one_sided
                return res
            except Unsorted:
                continue
            finally:
                sb.close()
        finally:
            sa.close()
    raise AssertionError('unreachable: a whole bag is sorted')  # pragma: no cover


def format_compare(res: CompareResult, name_a: str, name_b: str, rtol: float, atol: float) -> str:
    """Return the report of :func:`compare_bags`: counts, missing stamps, worst error."""
    lines = [
        f'compare: {name_a} ({res.n_a} feedforward) vs {name_b} ({res.n_b}): {res.common} common '
        f'stamps, rtol={rtol:g} atol={atol:g}'
    ]
    if res.compared:
        lines.append(f'  also compared: {", ".join(res.compared)}')
    if res.one_sided:
        lines.append('  not compared (in one bag only): ' + ', '.join(
            f'{t} ({name_a if side == "A" else name_b})' for t, side in res.one_sided.items()
        ))
    for label, miss, n, where in (
        ('missing in B', res.missing_in_b, res.n_missing_in_b, name_b),
        ('missing in A', res.missing_in_a, res.n_missing_in_a, name_a),
    ):
        if miss:
            lines.append(f'  {n} stamp(s) {label} ({where}), first {format_ns(miss[0])}')
    lines += [f'  {p}' for p in res.problems]
    if res.worst is not None:
        w = res.worst
        where = f'stamp {format_ns(w["stamp"])}' if w['stamp'] is not None else (
            f'message {w["index"]}'
        )
        unit = 'motor' if w['field'].startswith('motors/') else 'leg'
        lines.append(
            f'  worst error: {w["field"]} {unit} {w["leg"]} at {where}: A={w["a"]:.12g} '
            f'B={w["b"]:.12g} |A-B|={w["error"]:.3g} ({w["ratio"]:.3g} x tolerance)'
        )
    lines.append(
        f'  {res.mismatches} value(s) out of tolerance'
        if res.mismatches
        else '  all values within tolerance'
    )
    lines.append('compare: OK' if res.ok else 'compare: MISMATCH')
    return '\n'.join(lines)
