"""The legs as marker data: colours, the rate limit, refused setpoints (no ROS)."""

import numpy as np

from stewart_dynamics.bags.cdr import encode_messages, new_message
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.markers import (
    fill_marker_array,
    force_colour,
    LegMarkerBuilder,
)
from stewart_dynamics.model.kinematics import bryan_quaternions


def test_force_colour_runs_green_yellow_red():
    np.testing.assert_array_equal(force_colour([0.0, 0.5, 1.0, 7.0]),
                                  [[0, 1, 0, 1], [1, 1, 0, 1], [1, 0, 0, 1], [1, 0, 0, 1]])


class _Out:
    """A stand-in for pipeline Outputs with the fields the builder reads."""

    def __init__(self, stamps, values, result, refused_stamps=(), refused_values=None,
                 reasons=()):
        self.stamps = np.asarray(stamps, dtype=np.int64)
        self.values = values
        self.result = result
        self.refused_stamps = np.asarray(refused_stamps, dtype=np.int64)
        self.refused_values = refused_values
        self.refused_reasons = tuple(reasons)

    def __len__(self):
        return len(self.stamps)


def _answered(config, z):
    n = len(z)
    p = np.c_[np.zeros((n, 2)), z]
    q = bryan_quaternions(np.zeros(n), np.zeros(n), np.zeros(n))
    zero = np.zeros((n, 3))
    r = config.model.inverse_dynamics(p, q, zero, zero, zero, zero)
    values = np.c_[p, q, zero, zero, zero, zero]
    return values, r


def test_rate_limit_and_colours_and_the_refused_setpoint():
    config = FeedforwardConfig.from_values({'markers.force_scale': 30.0, 'markers.rate': 100.0})
    builder = LegMarkerBuilder(config.params, config.limits, config.marker_force_scale,
                               config.marker_rate)
    stamps = 10**18 + 10**6 * np.arange(25)  # 1 kHz for 24 ms: drawn every 10 ms
    values, r = _answered(config, np.full(25, 0.78))
    bad = np.r_[0.0, 0.0, 1.3, 0.0, 0.0, 0.0, 1.0, np.zeros(12)]
    out = _Out(stamps, values, r, [10**18 + 25 * 10**6], bad[None], ['leg_length_limits'])
    drawings = builder.build(out)
    assert [d.stamp_ns - 10**18 for d in drawings] == [0, 10**7, 2 * 10**7, 25 * 10**6]
    home = drawings[0]
    # +15.47 N against 30 N: a little past half way, r = 1, g = 2 (1 - f)
    f = 15.472 / 30.0
    np.testing.assert_allclose(home.leg_rgba[:, :2], np.tile([1.0, 2 * (1 - f)], (6, 1)),
                               atol=1e-3)
    assert home.labels[0] == 'leg_1 +15.5 N' and home.refused == ''
    np.testing.assert_array_equal(home.A, config.params.base_anchors)
    refused = drawings[-1]
    assert refused.refused == 'leg_length_limits'
    np.testing.assert_array_equal(refused.leg_rgba[:, 0], np.full(6, 0.55))
    # one MarkerArray through the codec's fallback: 2 + 6 + 1 markers
    stamp = new_message('builtin_interfaces/msg/Time')
    msg = fill_marker_array(new_message, 'stewart_base', refused, stamp)
    assert len(msg.markers) == 9 and msg.markers[-1].text == 'setpoint refused: leg_length_limits'
    (blob,) = encode_messages('visualization_msgs/msg/MarkerArray', [msg])
    from stewart_dynamics.bags.cdr import typestore

    back = typestore().deserialize_cdr(blob, 'visualization_msgs/msg/MarkerArray')
    pts = np.array([[p.x, p.y, p.z] for p in back.markers[0].points]).reshape(6, 2, 3)
    np.testing.assert_array_equal(pts[:, 1], refused.B)
