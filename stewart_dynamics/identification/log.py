"""
``stewart-dynamics identify``: identification from a robot's bag, its checks and its output file.

The library behind the verb (issue 12): read a bag of ``sensor_msgs/JointState`` at a fixed rate,
``<ns>/motors/joint_states`` (names ``actuator.joint_names``: motor angle theta_m [rad], speed
omega_m [rad/s] or empty, torque tau_m [N m]) or, when the bag has no motor states,
``<ns>/legs/joint_states`` (names ``joint_names``: leg length l [m], rate dl/dt [m/s] (unused),
force at the leg [N], e.g. from load cells; the drive terms are then not identified). The names
may come in any order per message: each message is reordered by name. The checks (each a
:class:`LogError`, one line, exit status 2): the topic present and of type JointState, every
configured name in every message, position and effort of six values, velocity six or empty (all
or none), every value finite, header stamps strictly increasing and regular: every interval within
:data:`RATE_TOLERANCE` (5 %) of the median interval, whose inverse is the rate.

When the effort is a command held from its stamp to the next one (``hold='zoh'``, the default:
what a drive applies, and what ``simulate`` logs), its mean acts half an interval after its stamp;
a log of forces measured at the stamp is ``hold='sample'``. With ``'zoh'`` the positions and
velocities are interpolated to the mid-intervals by the four-point cubic
``(-x_(k-1) + 9 x_k + 9 x_(k+1) - x_(k+2)) / 16`` (error O(dt^4)) and paired with effort k
(:func:`held_to_midpoints`); ignoring the hold biases the estimate (on the plant, 20 N s/m of
viscous friction comes out as 3: the half-sample lag of the inertial torque looks like negative
damping).

:func:`identify_bag` runs :func:`~stewart_dynamics.identification.identify_motor_log` or
``identify_force_log`` with START's geometry and drive kinematics, then predicts the log (and the
validation log) with the consistent identified set: the RMS residual of the torques (or forces)
relative to their RMS, over the samples whose states are trustworthy. :func:`write_parameter_file`
writes START's file with the identified values (nested keys of the ``stewart_feedforward:
ros__parameters:`` section; START's comments are not kept) under a header comment, atomically.
"""

from __future__ import annotations

from dataclasses import dataclass
import datetime
import math
from pathlib import Path
from typing import Optional

import numpy as np

from stewart_dynamics import identification
from stewart_dynamics.errors import ToolError
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.stamps import to_ns as stamp_to_ns
from stewart_dynamics.model import regressor
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'RATE_TOLERANCE',
    'RELATIVE_STD_WARNING',
    'EXCITATION_ADVICE',
    'LogError',
    'JointLog',
    'read_joint_log',
    'held_to_midpoints',
    'check_stamps',
    'log_states',
    'predict_log',
    'Prediction',
    'IdentifyReport',
    'identify_bag',
    'write_parameters',
    'write_parameter_file',
    'provenance_lines',
]

#: Largest departure of a sample interval from the median interval, relative to it.
RATE_TOLERANCE = 0.05
#: A determined base parameter whose standard deviation exceeds this fraction of the larger of
#: its estimate and its plausible size (``parameter_scales``; a product of inertia that is zero
#: has no relative uncertainty) is named in a warning.
RELATIVE_STD_WARNING = 0.2
#: What to do about a poor excitation (``{start}``: the START file).
EXCITATION_ADVICE = ('To fix it, record an excitation designed for the machine: '
                     'stewart-dynamics trajectory --profile excitation --optimize --params '
                     '{start} --output BAG, run it on the machine and identify from that log')
#: What to do about a leg parameter the log determines poorly.
LEG_ADVICE = ('The legs change the torques little, so this costs little in prediction (the '
              'residuals above say how much); to identify it, record an excitation with wider '
              'leg swings (stewart-dynamics trajectory --profile excitation --optimize; if it '
              'prints a scale below 1, the limit it names bounds the swings: relax it if the '
              "machine allows), or keep START's value if START's legs are known")
MOTOR_TOPIC = topics.MOTOR_STATES.name
LEG_TOPIC = topics.LEG_STATES.name
_JOINT_STATE = topics.MOTOR_STATES.type


class LogError(ToolError):
    """A log that cannot be identified from: missing topic or joint, NaN, irregular stamps."""


@dataclass
class JointLog:
    """
    Six joint series of a bag at a fixed rate, columns in the configured name order.

    ``kind`` ``'motor_torques'`` (motor angle [rad], speed [rad/s], torque [N m]) or
    ``'leg_forces'`` (leg length [m], rate [m/s], force [N]); ``stamps`` (N,) int64 header stamps
    [ns]; ``rate`` [Hz]; ``positions``, ``efforts`` (N, 6); ``velocities`` (N, 6) or None (the
    messages carried none); ``topic`` the topic read; ``path`` the bag.
    """

    kind: str
    path: Path
    topic: str
    stamps: np.ndarray
    rate: float
    positions: np.ndarray
    velocities: Optional[np.ndarray]
    efforts: np.ndarray


def check_stamps(stamps: np.ndarray, what: str) -> float:
    """Return the rate [Hz] of strictly increasing, regular stamps [ns]; else raise LogError."""
    if stamps.size < 3:
        raise LogError(f'{what}: {stamps.size} messages, too few to identify from')
    dt = np.diff(stamps)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise LogError(f'{what}: stamps are not strictly increasing (message {k}: '
                       f'{int(stamps[k])} ns after {int(stamps[k - 1])} ns)')
    med = float(np.median(dt))
    dev = np.abs(dt - med) / med
    k = int(np.argmax(dev))
    if dev[k] > RATE_TOLERANCE:
        raise LogError(f'{what}: the rate is not fixed: interval {k + 1} is '
                       f'{dt[k] * 1e-6:.6g} ms, the median {med * 1e-6:.6g} ms (accepted: within '
                       f'{100 * RATE_TOLERANCE:g} %)')
    return 1e9 / med


def read_joint_log(path, start: PlatformParameters, namespace: str = '') -> JointLog:
    """Read the motor states of the bag ``path`` or, without them, its leg states (module doc)."""
    from stewart_dynamics import bags

    path = Path(path)
    found = bags.bag_topics(path)
    motor, leg = f'{namespace}/{MOTOR_TOPIC}', f'{namespace}/{LEG_TOPIC}'
    if motor in found:
        topic, kind, names = motor, 'motor_torques', tuple(start.actuator_joint_names)
    elif leg in found:
        topic, kind, names = leg, 'leg_forces', tuple(start.joint_names)
    else:
        raise LogError(f'{path}: neither {motor} nor {leg} (topics: {sorted(found)})')
    if found[topic] != _JOINT_STATE:
        raise LogError(f'{path}: {topic} is {found[topic]}, not {_JOINT_STATE}')
    stamps, pos, vel, eff = [], [], [], []
    with_speed = None
    for k, m in enumerate(bags.read_messages(path, [topic])):
        msg = m.msg
        where = f'{path}: {topic} message {k}'
        index = {n: i for i, n in enumerate(msg.name)}
        missing = [n for n in names if n not in index]
        if missing:
            raise LogError(f'{where}: joint(s) {missing} missing (names: {list(msg.name)})')
        order = [index[n] for n in names]
        n_names = len(msg.name)
        if len(msg.position) != n_names or len(msg.effort) != n_names:
            raise LogError(f'{where}: position and effort must have one value per name')
        speed = len(msg.velocity) == n_names
        if len(msg.velocity) not in (0, n_names) or with_speed not in (None, speed):
            raise LogError(f'{where}: velocity must be empty in every message or have one value '
                           'per name in every message')
        with_speed = speed
        row = [np.asarray(msg.position, dtype=float)[order],
               np.asarray(msg.effort, dtype=float)[order]]
        if speed:
            row.append(np.asarray(msg.velocity, dtype=float)[order])
        for v in row:
            if not np.isfinite(v).all():
                raise LogError(f'{where}: a value is not finite ({v.tolist()})')
        stamps.append(stamp_to_ns(msg.header.stamp))
        pos.append(row[0])
        eff.append(row[1])
        if speed:
            vel.append(row[2])
    stamps_ = np.asarray(stamps, dtype=np.int64)
    rate = check_stamps(stamps_, f'{path}: {topic}')
    return JointLog(kind, path, topic, stamps_, rate, np.array(pos),
                    np.array(vel) if with_speed else None, np.array(eff))


def held_to_midpoints(log: JointLog) -> JointLog:
    """Return ``log`` with positions and velocities at the mid-intervals, efforts 1..N-3."""
    def mid(x):
        return None if x is None else (-x[:-3] + 9 * x[1:-2] + 9 * x[2:-1] - x[3:]) / 16

    stamps = log.stamps[1:-2] + (log.stamps[2:-1] - log.stamps[1:-2]) // 2
    return JointLog(log.kind, log.path, log.topic, stamps, log.rate, mid(log.positions),
                    mid(log.velocities), log.efforts[1:-2])


@dataclass
class Prediction:
    """
    The model against a log: ``relative_rms`` (6,) residual RMS / signal RMS per channel.

    ``rms`` over all channels, ``samples`` the valid samples compared; ``floor`` the share of
    the signal RMS above the differentiator's band (the efforts less their Savitzky-Golay
    smoothing with the states' window and order): sensor noise and the controller's fast
    content, which the smoothed states hardly predict; a residual near it is not model error.
    """

    relative_rms: np.ndarray
    rms: float
    samples: int
    floor: float

    @property
    def overall(self) -> float:
        """Return the residual RMS over all channels relative to the signal RMS over them all."""
        return float(self.rms)


def log_states(log: JointLog, start: PlatformParameters,
               window_seconds: float = identification.DEFAULT_WINDOW_SECONDS,
               polyorder: int = identification.DEFAULT_POLYORDER):
    """
    Return the log's :class:`~stewart_dynamics.identification.LogStates`, as the fit has them.

    The legs come from the log (``zero_length + r s_m (theta_m - theta_0)`` with START's drive
    for motor logs), the states by the same forward kinematics and Savitzky-Golay derivatives
    as the fit (:func:`~stewart_dynamics.identification.states_from_lengths`). Raises
    :class:`LogError` when no sample has a trustworthy state.
    """
    if log.kind == 'motor_torques':
        from stewart_dynamics.model import drive

        lengths = drive.leg_lengths(start, log.positions)
    else:
        lengths = log.positions
    states = identification.states_from_lengths(start, lengths, log.rate, window_seconds,
                                                polyorder)
    if not states.valid.any():
        raise LogError(f'{log.path}: no sample has a trustworthy state')
    return states


def predict_log(params: PlatformParameters, log: JointLog, start: PlatformParameters,
                window_seconds: float = identification.DEFAULT_WINDOW_SECONDS,
                polyorder: int = identification.DEFAULT_POLYORDER,
                states=None) -> Prediction:
    """
    Predict the efforts of ``log`` with ``params``; states from START's drive kinematics.

    ``states``: :func:`log_states` of ``log`` (computed here if None; pass it to predict one log
    with several parameter sets). The model's ``motor_torques`` [N m] (or ``forces`` Gamma [N])
    are compared with the log's efforts on the valid samples.
    """
    if states is None:
        states = log_states(log, start, window_seconds, polyorder)
    rows = states.valid
    out = PlatformModel(params).inverse_dynamics(*states.state(rows))
    pred = out.motor_torques if log.kind == 'motor_torques' else out.forces
    meas = log.efforts[rows]
    res = pred - meas
    rel = np.sqrt(np.mean(res**2, axis=0) / np.mean(meas**2, axis=0))
    overall = float(np.sqrt(np.mean(res**2) / np.mean(meas**2)))
    smooth = identification.savgol(log.efforts, states.window, polyorder)[rows]
    floor = float(np.sqrt(np.mean((meas - smooth) ** 2) / np.mean(meas**2)))
    return Prediction(rel, overall, int(rows.sum()), floor)


@dataclass
class IdentifyReport:
    """
    What :func:`identify_bag` found: the result, the logs, the predictions, the warnings.

    ``start`` the START parameter set the log was identified against; ``start_fit`` and
    ``start_validation`` its own predictions of the logs (what the residuals are judged by).
    """

    result: identification.IdentificationResult
    log: JointLog
    fit: Prediction
    validation_log: Optional[JointLog]
    validation: Optional[Prediction]
    warnings: tuple
    wall_time: float
    start: Optional[PlatformParameters] = None
    start_fit: Optional[Prediction] = None
    start_validation: Optional[Prediction] = None

    def text(self) -> str:
        """Return what the verb prints: the table, the residuals, the warnings."""
        unit = 'torque' if self.log.kind == 'motor_torques' else 'force'
        r = self.result
        lines = [f'identify: {self.log.path} ({self.log.topic}, {r.samples} samples '
                 f'at {self.log.rate:.6g} Hz, {int(r.used.sum())} used), rank {r.base.rank}, '
                 f'condition {r.condition:.4g} (bound '
                 f'{identification.POOR_EXCITATION_CONDITION:g})',
                 r.method(),
                 r.table(),
                 f'RMS {unit} residual on the log: {100 * self.fit.rms:.3f} % '
                 f'(per channel {_percent(self.fit.relative_rms)})'
                 + _against(self.start_fit, self.fit, unit)]
        if self.validation is not None:
            lines.append(f'RMS {unit} residual on {self.validation_log.path}: '
                         f'{100 * self.validation.rms:.3f} % '
                         f'(per channel {_percent(self.validation.relative_rms)})'
                         + _against(self.start_validation, self.validation, unit))
        lines += [f'warning: {w}' for w in self.warnings]
        lines.append(f'identify: {self.wall_time:.1f} s')
        return '\n'.join(lines)


def _outside_leg_limits(log: JointLog, start: PlatformParameters, limits) -> str:
    """
    Return a warning when the log's legs leave START's leg-length limits, else ''.

    The legs of a motor log are START's drive kinematics of its angles (``zero_length + r s_m
    (theta_m - theta_0)``); a machine that ran outside its own limits is more likely a wrong
    drive constant in START (zero length, lead, gear ratio, mounting sign, zero offset).
    """
    if log.kind == 'motor_torques':
        from stewart_dynamics.model import drive

        lengths = drive.leg_lengths(start, log.positions)
    else:
        lengths = log.positions
    lo, hi = float(np.nanmin(lengths)), float(np.nanmax(lengths))
    if limits.leg_length_min <= lo and hi <= limits.leg_length_max:
        return ''
    return (f"the log's legs reach {lo:.4g} to {hi:.4g} m, outside START's leg_length_limits "
            f"[{limits.leg_length_min:g}, {limits.leg_length_max:g}] m: check the drive's known "
            'constants in START (zero_length, screw_lead, gear_ratio, motor_signs, '
            'zero_offsets); a wrong one is absorbed by the fit, not shown by its residual')


def _against(start: Optional[Prediction], fit: Prediction, unit: str) -> str:
    """Return what a residual is to be judged against: START's, and the log's floor."""
    out = '' if start is None else f"; START's: {100 * start.rms:.3f} %"
    return out + (f"; the log's fast content (its {unit} above the differentiator's band: "
                  f'noise, fast control), near which a residual is not model error: '
                  f'{100 * fit.floor:.3f} %')


def _percent(values) -> str:
    return ' '.join(f'{100 * v:.2f}%' for v in values)


def identify_bag(log_path, start_path, namespace: str = '', validate=None, hold: str = 'zoh',
                 **options) -> IdentifyReport:
    """
    Identify from the bag ``log_path`` with START from ``start_path``; predict ``validate``.

    ``hold`` ``'zoh'`` or ``'sample'`` (module docstring), for both logs.
    ``options`` go to :func:`~stewart_dynamics.identification.identify_motor_log` (or
    ``identify_force_log``). Raises :class:`LogError` for a bad log,
    :class:`~stewart_dynamics.feedforward.param_file.ParameterFileError` for a bad START.
    """
    import time

    from stewart_dynamics.feedforward.param_file import load_config

    t0 = time.perf_counter()
    config = load_config(start_path)
    start = config.params
    if hold not in ('zoh', 'sample'):
        raise ValueError(f"hold must be 'zoh' or 'sample', got {hold!r}")
    raw = read_joint_log(log_path, start, namespace)
    try:
        if raw.kind == 'motor_torques':
            result = identification.identify_motor_log(
                start, raw.rate, raw.positions, raw.efforts, raw.velocities, hold=hold,
                **options)
        else:
            options.pop('low_speed_factor', None)  # no drive friction in a leg-force log
            result = identification.identify_force_log(
                start, raw.rate, raw.positions, raw.efforts, hold=hold, **options)
    except ValueError as exc:
        raise LogError(f'{log_path}: {exc}') from None
    log = held_to_midpoints(raw) if hold == 'zoh' else raw
    if result.consistent is None:
        raise LogError(f'{log_path}: no physically consistent parameter set fits the log')
    warnings = []
    reach = _outside_leg_limits(raw, start, config.limits)
    if reach:
        warnings.append(reach)
    if result.poorly_excited:
        warnings.append(f'poor excitation: {"; ".join(result.excitation_warnings)}. '
                        f'{EXCITATION_ADVICE.format(start=start_path)}')
    named = (np.zeros(result.base.rank, dtype=bool) if result.named is None
             else result.named)
    for k, label in enumerate(result.base.labels):
        size = max(abs(result.estimate[k]), result.scale[k])
        if named[k]:
            continue  # in the poor-excitation warning
        if result.determined[k] and result.std[k] > RELATIVE_STD_WARNING * size:
            warnings.append(f'{label}: standard deviation {result.std[k]:.3g} is '
                            f'{100 * result.std[k] / size:.3g} % of max(|estimate|, plausible '
                            f'size {result.scale[k]:.3g}) (above '
                            f'{100 * RELATIVE_STD_WARNING:g} %)'
                            + (f'. {LEG_ADVICE}' if label.split('.')[0] in ('cylinder', 'piston')
                               else ''))
    held, moved = held_at_start(result)
    said = {result.base.labels[k] for k in np.flatnonzero(named)}  # by the excitation warning
    held = [label for label in held if label not in said]
    moved = [m for m in moved if m[0] not in said]
    if held:
        warnings.append(f'not determined by the log, held at START: {", ".join(held)}')
    if moved:
        warnings.append('not determined by the log, moved off START by the rigid-body '
                        f'conditions: {_moved_text(moved)}')
    mass, far = cylinder_mass_note(result, start)
    if far:
        warnings.append(mass)
    warnings += result.fit_warnings
    states = log_states(log, start)
    fit = predict_log(result.consistent, log, start, states=states)
    start_fit = predict_log(start, log, start, states=states)
    vlog = vpred = start_vpred = None
    if validate is not None:
        vlog = read_joint_log(validate, start, namespace)
        if hold == 'zoh':
            vlog = held_to_midpoints(vlog)
        if vlog.kind != log.kind:
            raise LogError(f'{validate}: {vlog.topic}, but the log is {log.topic}')
        states = log_states(vlog, start)
        vpred = predict_log(result.consistent, vlog, start, states=states)
        start_vpred = predict_log(start, vlog, start, states=states)
    return IdentifyReport(result, log, fit, vlog, vpred, tuple(warnings),
                          time.perf_counter() - t0, start, start_fit, start_vpred)


def write_parameters(path, template_path, params: PlatformParameters, header=()) -> Path:
    """
    Write the parameter file ``template_path`` with the model parameters of ``params``, atomically.

    The section of the template that applies to ``stewart_feedforward`` (the most specific:
    its plain key, ``/**/stewart_feedforward`` or ``/**``) gets every model parameter as nested
    keys (``geometry: base_anchors:``); the other parameters of the template stay; ``header``
    lines become ``#`` comments on top (the template's own comments are not kept), through
    :func:`stewart_dynamics.model.param_files.write_parameter_file`. An existing directory at
    ``path`` is refused (:class:`~stewart_dynamics.paths.OutputPathError`).
    """
    from stewart_dynamics.model.param_files import write_parameter_file as write_file

    return write_file(path, template_path, topics.FEEDFORWARD_NODE, params.to_flat_dict(), header)


#: A written cylinder mass more than this factor from START's (either way) is a header WARNING.
CYLINDER_MASS_WARNING = 3.0
#: A base parameter the log does not determine counts as moved off START when the written
#: value differs from START's by more than this share of its plausible size.
MOVED_FROM_START = 1e-3


def held_at_start(result: identification.IdentificationResult) -> tuple[list, list]:
    """
    Split the base parameters the log does not determine: held at START, or moved off it.

    The consistent step may move one to make a rigid body with the identified values (the
    regulariser only pulls it towards START). Returns ``(held, moved)``: the labels held (within
    :data:`MOVED_FROM_START` of their plausible size), and ``(label, START's value, written
    value)`` of the others.
    """
    r = result
    held, moved = [], []
    for k in np.flatnonzero(~np.asarray(r.determined, dtype=bool)):
        label = r.base.labels[k]
        written = float(r.consistent_base[k]) if r.consistent_base is not None else r.start[k]
        if abs(written - r.start[k]) <= MOVED_FROM_START * r.scale[k]:
            held.append(label)
        else:
            moved.append((label, float(r.start[k]), written))
    return held, moved


def cylinder_mass_note(result: identification.IdentificationResult,
                       start: Optional[PlatformParameters]) -> tuple[str, bool]:
    """
    Return what to say of a written cylinder mass that is not START's, and if it is far off.

    Only ``m1 c1`` enters the model; the consistent set pulls ``m1`` towards START's, but a
    rigid cylinder needs ``m1 >= (m1 c1)^2 / Sigma_xx``. ``''`` when it is START's (to 1e-3);
    far when more than :data:`CYLINDER_MASS_WARNING` times off either way.
    """
    r = result
    if start is None or r.consistent is None or math.isclose(
            r.consistent.cylinder_mass, start.cylinder_mass, rel_tol=1e-3):
        return '', False
    ratio = r.consistent.cylinder_mass / start.cylinder_mass
    far = not 1.0 / CYLINDER_MASS_WARNING <= ratio <= CYLINDER_MASS_WARNING
    text = (f"the cylinder mass {r.consistent.cylinder_mass:.4g} kg is not START's "
            f'{start.cylinder_mass:.4g} kg: a rigid cylinder with the written first moment and '
            'inertia needs m1 >= (m1 c1)^2 / Sigma_xx (only m1 c1 enters the model; the mass is '
            'not identified)')
    if far:
        text += (f"; {ratio:.3g} times START's: check the cylinder sums' standard deviations "
                 "and START's drive constants (a wrong gear ratio or lead shows here)")
    return text, far


def _moved_text(moved) -> str:
    return ', '.join(f'{label} (START {a:.4g}, written {b:.4g})' for label, a, b in moved)


def provenance_lines(result: identification.IdentificationResult,
                     start: Optional[PlatformParameters] = None) -> list:
    """
    Return the header lines that say where each written value comes from.

    Identified: the base parameters the log determines (each a sum, named as in the table);
    split by a rule: the parameters the base parameters absorb and the share of each link in
    a sum (the consistent set's choice nearest START, not identified one by one); held at
    START: the base parameters the log does not determine (:func:`held_at_start`; those the
    rigid-body conditions moved are listed with both values, as is the cylinder mass when it is
    not ``start``'s); known: START's constants. With the Stribeck column, the static friction
    is written as ``F_c + (F_s - F_c)`` and its speed ``v_s`` is one of START's known
    constants, like ``v_c``.
    """
    r = result
    stribeck = regressor.STRIBECK_PARAMETER.name in r.names
    labels = r.base.labels
    names = r.names
    found = [labels[k] for k in range(r.base.rank) if r.determined[k]]
    held, moved = held_at_start(r)
    grouped = [names[i] for i in r.base.dependent]
    lines = ['identified (base parameters the log determines; a sum is known as a sum): '
             + ', '.join(found)]
    poor = [f'{labels[k]} ({100 * r.std[k] / max(abs(r.estimate[k]), r.scale[k]):.3g} %)'
            for k in range(r.base.rank) if r.determined[k]
            and r.std[k] > RELATIVE_STD_WARNING * max(abs(r.estimate[k]), r.scale[k])]
    if poor:
        lines.append(f'of these, poorly (standard deviation above {100 * RELATIVE_STD_WARNING:g} '
                     '% of max(|estimate|, plausible size)): ' + ', '.join(poor))
    if stribeck:
        lines.append('static friction: actuator.static_friction = drive.Fc + '
                     f'{regressor.STRIBECK_PARAMETER.name} (the Stribeck excess, identified '
                     'where listed above, else held at START)')
    lines.append('split by a rule, not identified one by one: '
                 + (', '.join(grouped) + ', ' if grouped else '')
                 + 'the cylinder/piston share of each sum, the platform/piston share of the '
                 "mass (and so the platform's mass and CoM, its first moments over that mass), "
                 'the cylinder mass and CoM (only m1 c1 enters), the screw/rotor share '
                 'of drive.J: the physically consistent set nearest START in plausible sizes')
    if held:
        lines.append('held at START (the log does not determine them): ' + ', '.join(held))
    if moved:
        lines.append('not determined by the log, moved off START by the rigid-body conditions '
                     "(START's value is no rigid body with the identified ones): "
                     + _moved_text(moved))
    mass, far = cylinder_mass_note(r, start)
    if mass:
        lines.append(('WARNING: ' if far else '') + mass)
    lines.append('known, from START: geometry, gravity, the piston reference length, the '
                 "drive's lead, gear ratio, efficiency, zero length, torque constant and "
                 'Coulomb smoothing speed'
                 + (' and Stribeck speed (actuator.stribeck_velocity)' if stribeck else ''))
    lines += [f'WARNING: {w}' for w in r.fit_warnings]
    return lines


def write_parameter_file(path, start_path, report: IdentifyReport) -> Path:
    """
    Write START's parameter file with the identified (consistent) values to ``path`` atomically.

    The header comment states the log, the date (UTC), the fit and validation residuals, the
    condition number and what is identified, split by a rule or held at START
    (:func:`provenance_lines`), then :func:`write_parameters`.
    """
    r = report.result
    now = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M:%S UTC')
    unit = 'torque' if report.log.kind == 'motor_torques' else 'force'
    header = [f'Identified by stewart-dynamics identify on {now}',
              f'log: {report.log.path} ({report.log.topic}, {r.samples} samples '
              f'at {report.log.rate:.6g} Hz); START: {start_path}',
              f'fit: RMS {unit} residual {100 * report.fit.rms:.3f} % of the RMS {unit}, '
              f'condition {r.condition:.4g}, rank {r.base.rank}'
              f'{" (POORLY EXCITED)" if r.poorly_excited else ""}']
    if report.validation is not None:
        header.append(f'validation: {report.validation_log.path}: RMS {unit} residual '
                      f'{100 * report.validation.rms:.3f} %')
    header += provenance_lines(r, report.start)
    return write_parameters(path, start_path, r.consistent, header)
