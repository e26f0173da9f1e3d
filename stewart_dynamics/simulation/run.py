"""
A setpoint bag through the closed loop: the library function of ``stewart-dynamics simulate``.

:func:`checked_setpoints` applies the node's input checks (frame ids, finite values, unit
quaternions: :func:`~stewart_dynamics.feedforward.checks.input_rejections`) to a batch and
**refuses** the batch at the first failing setpoint (:class:`SimulationError` naming its stamp
and reason). A closed loop needs every setpoint: skipping one would hold the drive's last command
across a gap the trajectory does not have, so the tracking figures would measure the gap, not the
feedforward. Quaternions within the node's tolerance are normalised, as the node does.

:func:`simulate_bag` reads the bag (:func:`~stewart_dynamics.bags.read_setpoints`, strict:
unpaired, duplicate or malformed setpoints are a :class:`~stewart_dynamics.bags.BagError`),
checks it, runs :func:`~stewart_dynamics.simulation.simulate.simulate` with the MODEL's
parameters for the feedforward and the PLANT's for the machine, and writes the log bag atomically
(:func:`~stewart_dynamics.simulation.simulate.write_simulation_bag`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional, Sequence, Union

from stewart_dynamics import bags
from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.checks import input_rejections
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.paths import check_output_path
from stewart_dynamics.simulation.simulate import (
    SensorNoise,
    simulate,
    SimulationError,
    SimulationResult,
    write_simulation_bag,
)

__all__ = ['checked_setpoints', 'simulate_bag']

PathLike = Union[str, 'os.PathLike[str]']


def checked_setpoints(
    batch: SetpointBatch, base_frame: str, frame_ids: Optional[Sequence[tuple]] = None
) -> SetpointBatch:
    """
    Return ``batch`` with normalised quaternions if every setpoint passes the node's input checks.

    ``base_frame``: the frame id the setpoints must be in (R_b; an empty frame id passes, as in
    the node). ``frame_ids``: per setpoint the header frame ids of its parts; default: the batch's
    ``frame_id`` for all. Raises :class:`SimulationError` naming the first refused setpoint (its
    index, stamp, the node's reason and detail).
    """
    n = len(batch)
    if frame_ids is None:
        frame_ids = [(batch.frame_id,)] * n
    values, rejections = input_rejections(batch.values, frame_ids, base_frame)
    for k, rejection in enumerate(rejections):
        if rejection is not None:
            raise SimulationError(
                f'setpoint {k} (stamp {stamps.format_ns(int(batch.stamps[k]))}) refused '
                f'({rejection.reason}): {rejection.detail}; a closed loop needs every setpoint'
            )
    return SetpointBatch(batch.stamps, values, batch.frame_id or base_frame)


def _check_frames(input_path: PathLike, namespace: str, base_frame: str) -> None:
    """Refuse the first input message whose header frame id is neither ``base_frame`` nor empty."""
    # read_setpoints keeps one frame id per batch (the first setpoint's): the others are read here
    for m in bags.read_messages(input_path, bags.input_topics(input_path, namespace)):
        frame = m.msg.header.frame_id
        if frame and frame != base_frame:
            raise SimulationError(
                f'{m.topic} at stamp {stamps.format_ns(stamps.to_ns(m.msg.header.stamp))} '
                f"refused (wrong_frame): frame_id '{frame}' is not the base frame "
                f"'{base_frame}'; a closed loop needs every setpoint"
            )


def simulate_bag(
    input_path: PathLike,
    model_file: PathLike,
    output: Optional[PathLike],
    *,
    plant_file: Optional[PathLike] = None,
    namespace: str = '',
    kp: Optional[float] = None,
    kd: Optional[float] = None,
    feedforward: bool = True,
    noise: Optional[SensorNoise] = None,
) -> SimulationResult:
    """
    Simulate the setpoints of the bag ``input_path`` in closed loop; write the log to ``output``.

    ``model_file``: the node's parameter file the feedforward uses (MODEL); ``plant_file``: the
    machine's (PLANT; default: the same file). ``namespace``: of the input topics. ``kp`` [N
    m/rad], ``kd`` [N m s/rad] at the motor (None: the model's default gains); ``feedforward``,
    ``noise`` as :func:`simulate`. ``output=None`` writes nothing. Raises
    :class:`~stewart_dynamics.bags.BagError` (bad bag),
    :class:`~stewart_dynamics.feedforward.param_file.ParameterFileError` (bad file) and
    :class:`SimulationError` (a refused setpoint, a diverging run) and
    :class:`~stewart_dynamics.paths.OutputPathError` (``output`` is the input bag or
    a parameter file, inside one or containing one: nothing is read or written); nothing is left
    at ``output`` on error.
    """
    if output is not None:
        check_output_path(output, [input_path, model_file, plant_file])
    model = load_config(model_file).params
    plant = model if plant_file is None else load_config(plant_file).params
    raw = bags.read_setpoints(input_path, namespace)
    _check_frames(input_path, namespace, model.base_frame)
    batch = checked_setpoints(raw, model.base_frame)
    result = simulate(
        batch, model, plant, kp=kp, kd=kd, feedforward=feedforward, noise=noise
    )
    if output is not None:
        write_simulation_bag(Path(output), result)
    return result
