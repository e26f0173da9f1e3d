"""
Stamp-by-stamp comparison of two output bags' ``legs/feedforward`` (pure NumPy).

A value ``a`` of A matches ``b`` of B when ``|a - b| <= atol + rtol |b|`` (B is the reference).
``legs/effort_command`` has no stamp and is compared in message order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.bags.reader import FeedforwardSeries
from stewart_dynamics.feedforward.stamps import format_ns

__all__ = ['CompareResult', 'compare_feedforward', 'format_compare', 'Tally', 'FIELDS']

#: (FeedforwardSeries attribute, JointState field) of the values compared, in report order.
FIELDS = (('lengths', 'position'), ('rates', 'velocity'), ('forces', 'effort'))
#: Missing stamps kept in a :class:`CompareResult` per side (all are counted).
MISSING_KEPT = 1000


@dataclass
class CompareResult:
    """
    The outcome of :func:`compare_feedforward`; ``ok`` when nothing differs.

    ``n_a``, ``n_b``: feedforward messages; ``common``: stamps in both; ``missing_in_a`` /
    ``missing_in_b``: sorted stamps [ns] of one bag only (the first :data:`MISSING_KEPT` of them;
    ``n_missing_in_a`` / ``n_missing_in_b`` count them all); ``problems``: duplicate stamps,
    names, frames, effort command counts, in words; ``mismatches``: values out of tolerance;
    ``worst``: the element with the largest error relative to its tolerance (field, stamp, index,
    leg, a, b, error, ratio) or ``None``.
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

    def __post_init__(self) -> None:
        if self.n_missing_in_a is None:
            self.n_missing_in_a = len(self.missing_in_a)
        if self.n_missing_in_b is None:
            self.n_missing_in_b = len(self.missing_in_b)

    @property
    def ok(self) -> bool:
        """Tell whether the two bags agree: same stamps once each, every value in tolerance."""
        return not (self.missing_in_a or self.missing_in_b or self.problems or self.mismatches)


def _index(name: str, series: FeedforwardSeries, problems: List[str]) -> Dict[int, int]:
    st = np.asarray(series.stamps, dtype=np.int64)
    uniq, counts = np.unique(st, return_counts=True)
    if (counts > 1).any():
        problems.append(
            f'{name} has {int((counts > 1).sum())} duplicate stamp(s), first '
            f'{format_ns(int(uniq[counts > 1][0]))}'
        )
    return {int(x): i for i, x in enumerate(st)}


def compare_feedforward(
    a: FeedforwardSeries, b: FeedforwardSeries, rtol: float = 1e-6, atol: float = 1e-9
) -> CompareResult:
    """
    Compare A and B by header stamp: every stamp in both, once; names, frames and values equal.

    Position, velocity and effort must be within ``|a - b| <= atol + rtol |b|``; joint names and
    frame ids equal; ``legs/effort_command`` (no stamp) is compared in message order when both bags
    have it.
    """
    problems: List[str] = []
    ia = _index('A', a, problems)
    ib = _index('B', b, problems)
    missing_in_b = sorted(set(ia) - set(ib))
    missing_in_a = sorted(set(ib) - set(ia))
    common = sorted(set(ia) & set(ib))
    ka = np.array([ia[s] for s in common], dtype=int)
    kb = np.array([ib[s] for s in common], dtype=int)
    for k_a, k_b, s in zip(ka, kb, common):
        if tuple(a.names[k_a]) != tuple(b.names[k_b]):
            problems.append(
                f'joint names differ at {format_ns(s)}: {list(a.names[k_a])} vs '
                f'{list(b.names[k_b])}'
            )
            break
    for k_a, k_b, s in zip(ka, kb, common):
        if a.frame_ids[k_a] != b.frame_ids[k_b]:
            problems.append(
                f"frame_id differs at {format_ns(s)}: '{a.frame_ids[k_a]}' vs "
                f"'{b.frame_ids[k_b]}'"
            )
            break
    tally = Tally(rtol, atol)
    for attr, field in FIELDS:
        tally.check(field, getattr(a, attr)[ka], getattr(b, attr)[kb], common)
    ea, eb = a.effort_commands, b.effort_commands
    if len(ea) and len(eb):
        if len(ea) != len(eb):
            problems.append(f'effort_command count differs: {len(ea)} vs {len(eb)}')
        else:
            tally.check('effort_command', ea, eb, None)
    return CompareResult(
        len(a), len(b), len(common), missing_in_a[:MISSING_KEPT], missing_in_b[:MISSING_KEPT],
        problems, tally.mismatches, tally.worst, len(missing_in_a), len(missing_in_b),
    )  # fmt: skip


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


def format_compare(res: CompareResult, name_a: str, name_b: str, rtol: float, atol: float) -> str:
    """Return the report of :func:`compare_feedforward`: counts, missing stamps, worst error."""
    lines = [
        f'compare: {name_a} ({res.n_a} feedforward) vs {name_b} ({res.n_b}): {res.common} common '
        f'stamps, rtol={rtol:g} atol={atol:g}'
    ]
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
        lines.append(
            f'  worst error: {w["field"]} leg {w["leg"]} at {where}: A={w["a"]:.12g} '
            f'B={w["b"]:.12g} |A-B|={w["error"]:.3g} ({w["ratio"]:.3g} x tolerance)'
        )
    lines.append(
        f'  {res.mismatches} value(s) out of tolerance'
        if res.mismatches
        else '  all values within tolerance'
    )
    lines.append('compare: OK' if res.ok else 'compare: MISMATCH')
    return '\n'.join(lines)
