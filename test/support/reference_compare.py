"""
The comparison of two output bags written plainly, in memory: the reference of ``compare_bags``.

``legs/feedforward`` rows are indexed by stamp in dicts (the last message of a duplicate stamp
counts), compared on the common stamps in stamp order; ``legs/effort_command`` in message order
when both bags hold some. The words and the result type are the package's, so that a test can
ask the streamed merge of :mod:`stewart_dynamics.offline.compare` for the same result.
"""

from __future__ import annotations

from typing import Dict, List

import numpy as np

from stewart_dynamics.bags import FeedforwardSeries
from stewart_dynamics.feedforward.stamps import format_ns
from stewart_dynamics.offline.compare import CompareResult, FIELDS, MISSING_KEPT, Tally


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
    """Compare A and B by header stamp (B the reference for ``rtol``), the whole series at once."""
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
