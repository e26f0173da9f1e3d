"""
The README's comparison: PD alone and PD + FF, exact and 30 % heavier plant; the demo's part.

On a short paper trajectory (1 s at 1 kHz: the start of the figure-of-eight) with the default
parameters: the table has the four rows and the ratio column; the heavy plant is the model with
1.3 times the platform mass and inertia; the feedforward helps on both plants (30x and 15x on the
full 4 s run, docs/simulation.md); the figure is a PNG.
"""

import argparse

from bag_messages import setpoint_messages, write_bag
import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.cli import demo
from stewart_dynamics.feedforward import topics
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.paths import default_params
from stewart_dynamics.simulation.comparison import (
    comparison_table,
    heavier_payload,
    plot_tracking_error,
    tracking_comparison,
)
from stewart_dynamics.trajectories.paper import paper_trajectory

MODEL = PlatformParameters.default()
PNG = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def short():
    return paper_trajectory(1000.0, 1.0)


@pytest.fixture(scope='module')
def cmp(short):
    return tracking_comparison(short, MODEL, 'paper trajectory')


def test_heavier_payload_scales_mass_and_inertia_only():
    h = heavier_payload(MODEL, 1.3)
    assert h.platform_mass == pytest.approx(1.3 * MODEL.platform_mass, rel=1e-15)
    np.testing.assert_allclose(h.platform_inertia, 1.3 * np.asarray(MODEL.platform_inertia),
                               rtol=1e-15, atol=0)
    assert h.piston_mass == MODEL.piston_mass
    assert h.actuator_rotor_inertia == MODEL.actuator_rotor_inertia


def test_four_runs_same_gains_feedforward_helps_on_both_plants(cmp):
    gains = {r.gains for r in cmp.runs.values()}
    assert len(gains) == 1
    assert {k: r.feedforward for k, r in cmp.runs.items()} == {
        ('exact', False): False, ('exact', True): True,
        ('heavy', False): False, ('heavy', True): True,
    }
    assert cmp.ratio('exact') > 10.0
    assert cmp.ratio('heavy') > 5.0
    # the model misses the heavier payload: FF tracks the exact plant better than the heavy one
    assert cmp.runs[('exact', True)].errors.leg_rms < cmp.runs[('heavy', True)].errors.leg_rms


def test_table_rows_are_the_runs(cmp):
    lines = comparison_table(cmp)
    assert len(lines) == 6 and lines[1].startswith('|---')
    e = cmp.runs[('exact', True)].errors
    assert f'| exact (PLANT = MODEL) | PD + FF | {e.leg_rms * 1e6:.3f} |' in lines[3]
    assert f'**{cmp.ratio("exact"):.0f}x**' in lines[3]
    assert lines[4].startswith('| 30 % heavier payload | PD alone |')


def test_figure_is_a_png(cmp, tmp_path):
    path = plot_tracking_error(cmp, tmp_path / 'sub' / 'tracking_error.png')
    assert path.read_bytes()[:8] == PNG


def test_demo_closed_loop_part_writes_the_figure(tmp_path, short, capsys):
    """The demo's offline closed loop: the table printed, tracking_error.png, the ratio."""
    bag = write_bag(
        tmp_path / 'sp', bags.topic_map(topics.SETPOINT_PARTS), setpoint_messages(short)
    )
    args = argparse.Namespace(params=str(default_params()), trajectory=str(bag))
    figure, ratio = demo._closed_loop(args, tmp_path)
    assert figure == tmp_path / 'tracking_error.png'
    assert figure.read_bytes()[:8] == PNG
    assert ratio > demo.MIN_FEEDFORWARD_GAIN
    out = capsys.readouterr().out
    assert '| exact (PLANT = MODEL) | PD + FF |' in out
