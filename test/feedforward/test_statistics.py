"""The throttled refusal warnings of the node (feedforward/statistics.py), pure Python."""

from stewart_dynamics.feedforward.statistics import ThrottledWarnings


def test_throttled_warnings():
    logged, now = [], [0]
    warn = ThrottledWarnings(logged.append, 1000, clock=lambda: now[0])
    warn('a', 'first a')
    warn('a', 'second a')  # suppressed
    warn('b', 'first b')  # another key is not throttled
    now[0] = 999
    warn('a', 'third a')  # still inside the period
    now[0] = 1000
    warn('a', 'fourth a')
    warn('a', 'fifth a')
    now[0] = 2000
    warn('a', 'sixth a')
    assert logged == [
        'first a',
        'first b',
        "fourth a [+2 more 'a' since the last warning]",
        "sixth a [+1 more 'a' since the last warning]",
    ]
