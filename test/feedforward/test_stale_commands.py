"""The stale-command policy (commands.timeout): hold, or hold then zero once; and diagnostics."""

from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.stale import StaleCommands
from stewart_dynamics.feedforward.statistics import (
    FeedforwardStatistics,
    LEVEL_OK,
    LEVEL_WARN,
    STAMP_CLOCK_WINDOW_NS,
)

MS = 1_000_000


def test_timeout_zero_holds_the_last_command_forever():
    s = StaleCommands(0)
    s.published(0)
    assert not s.zero_due(10**15) and s.check_period_s() is None


def test_hold_for_the_timeout_then_zero_once_until_the_next_command():
    s = StaleCommands(200 * MS)
    assert not s.zero_due(10**12)  # nothing published yet: nothing to zero
    s.published(1000 * MS)
    assert not s.zero_due(1199 * MS)
    assert s.zero_due(1200 * MS)
    assert not s.zero_due(5000 * MS)  # once
    s.published(6000 * MS)
    assert not s.zero_due(6100 * MS) and s.zero_due(6250 * MS)
    assert s.check_period_s() == 0.02


def test_the_policy_comes_from_the_parameter_table():
    assert FeedforwardConfig.from_values({}).command_timeout_ns == 0
    cfg = FeedforwardConfig.from_values({'commands.timeout': 0.25})
    assert cfg.command_timeout_ns == 250 * MS


def test_diagnostics_warn_on_receive_latency_and_backlog_not_on_foreign_stamps():
    s = FeedforwardStatistics()
    s.record_receive(3 * MS, 3)
    level, _, values = s.report(1.0, 0, latency_warn_ns=50 * MS, backlog_warn=30)
    assert level == LEVEL_OK
    assert dict(values)['latency receive to publish max [ms]'] == '3.000'
    s.record_receive(80 * MS, 3)
    level, message, _ = s.report(1.0, 0, latency_warn_ns=50 * MS, backlog_warn=30)
    assert level == LEVEL_WARN and 'receive-to-publish latency max 80.0 ms' in message
    s.record_receive(1 * MS, 31)
    level, message, values = s.report(1.0, 0, latency_warn_ns=50 * MS, backlog_warn=30)
    assert level == LEVEL_WARN and '31 messages in one callback' in message
    # a replayed bag's stamps (days old): no stamp latency, said so
    s.record_latency(97_728_129_463 * MS)
    s.record_latency(-STAMP_CLOCK_WINDOW_NS - 1)
    _, _, values = s.report(1.0, 0)
    assert dict(values)['latency stamp to publish max [ms]'] == (
        'n/a (stamps not on the node clock)')
    s.record_latency(2 * MS)
    _, _, values = s.report(1.0, 0)
    assert dict(values)['latency stamp to publish max [ms]'] == '2.000'
