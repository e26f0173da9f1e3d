"""
ROS parameter declarations of the feedforward node, generated from the one parameter table.

Every :class:`~stewart_dynamics.model.parameters.ParameterSpec` of
:data:`~stewart_dynamics.feedforward.config.ALL_PARAMETERS` becomes one ``ParameterDescriptor``
(:func:`descriptor`): the description with units, a ``FloatingPointRange`` / ``IntegerRange`` for
bounded scalars, ``read_only``, the array length and element range as ``additional_constraints``
text, and ``dynamic_typing`` for doubles so that a YAML integer (``0`` for ``0.0``) is accepted
(the batch validator, :meth:`~stewart_dynamics.feedforward.config.FeedforwardConfig.from_values`,
converts it). :func:`declare_parameters` declares the table on a node; :func:`startup_warnings`
lists, in one warning, the overrides that are not the node's (ignored, as ROS does: a robot's
shared file with a ``/**`` section carries other nodes' parameters) and warns when a parameter file
gave the node none of its parameters (the namespace trap,
:mod:`stewart_dynamics.model.param_files`); :func:`proposed_values` merges a set-parameters request
into the current values. Validation itself lives in the pure layer: nothing here decides what is
valid.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Iterable, List, Mapping, Sequence, Tuple

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from stewart_dynamics.feedforward.config import (
    ALL_PARAMETERS,
    PARAMETERS_BY_NAME,
    plain_value,
    unknown_overrides,
)
from stewart_dynamics.model.param_files import params_file_warning, params_files
from stewart_dynamics.model.parameters import ParameterError, ParameterSpec

__all__ = [
    'descriptor',
    'declare_parameters',
    'startup_warnings',
    'proposed_values',
]

_INT64_MIN = -(2**63)
_INT64_MAX = 2**63 - 1


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """
    Return the ``ParameterDescriptor`` of one spec.

    ``description`` is the spec's (units included); ``read_only`` the spec's; bounded ``double``
    scalars get one ``FloatingPointRange`` (step 0: continuous), bounded ``integer`` scalars one
    ``IntegerRange`` (step 1). ``additional_constraints`` states the array length, the range of
    every element and, for doubles, that integers are accepted. ``dynamic_typing`` is set for the
    double kinds only: rclpy then accepts an integer where a double is declared, and the batch
    validator converts it; every other kind keeps rclpy's static type check.
    """
    d = ParameterDescriptor(
        name=spec.name,
        description=spec.description,
        read_only=spec.read_only,
        dynamic_typing=spec.kind in ('double', 'double_array'),
    )
    constraints = []
    if spec.length is not None:
        constraints.append(f'exactly {spec.length} elements')
    if spec.range_text:
        constraints.append(('each element in ' if spec.length else 'in ') + spec.range_text)
    if spec.choices:
        constraints.append('one of ' + ', '.join(spec.choices))
    if spec.kind in ('double', 'double_array'):
        constraints.append('integers are accepted and converted to doubles')
    d.additional_constraints = '; '.join(constraints)
    bounded = spec.min_value is not None or spec.max_value is not None
    if spec.kind == 'double' and bounded:
        d.floating_point_range = [
            FloatingPointRange(
                from_value=-math.inf if spec.min_value is None else float(spec.min_value),
                to_value=math.inf if spec.max_value is None else float(spec.max_value),
                step=0.0,
            )
        ]
    if spec.kind == 'integer' and bounded:
        d.integer_range = [
            IntegerRange(
                from_value=_INT64_MIN if spec.min_value is None else int(spec.min_value),
                to_value=_INT64_MAX if spec.max_value is None else int(spec.max_value),
                step=1,
            )
        ]
    return d


def declare_parameters(
    node: Node, specs: Sequence[ParameterSpec] = ALL_PARAMETERS
) -> Dict[str, Any]:
    """
    Declare every spec on ``node`` with its descriptor; return ``{name: value}`` (plain Python).

    The values are the parameter file's and command line's overrides, else the defaults. Raises
    :class:`~stewart_dynamics.model.parameters.ParameterError` naming the parameter for an override
    rclpy refuses (wrong type, out of range). Overrides that are not in the table are left alone
    (:func:`startup_warnings` names them).
    """
    values: Dict[str, Any] = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ParameterError(spec.name, str(exc)) from None
        values[spec.name] = plain_value(param.value)
    return values


def startup_warnings(node: Node, argv: Sequence[str]) -> List[str]:
    """
    Return the start-up warnings about the parameter overrides of ``node`` (at most two).

    * The overrides (from any matching section, ``/**`` included, or ``-p``) that are neither in
      the table nor rclpy's own: ignored, listed in ONE warning (a typo shows here too).
    * ``argv`` (the process's arguments) has a ``--params-file`` but no section matching the
      node's fully qualified name sets any of its parameters: the namespace trap, with the fix.
    """
    out = []
    unknown = unknown_overrides(getattr(node, '_parameter_overrides', {}))
    if unknown:
        out.append(
            f"ignoring {len(unknown)} parameter(s) that are not this node's (another node's, "
            f'or a typo): {", ".join(unknown)}'
        )
    trap = params_file_warning(
        params_files(argv), node.get_fully_qualified_name(), PARAMETERS_BY_NAME
    )
    if trap:
        out.append(trap)
    return out


def proposed_values(
    parameters: Iterable[Any], current: Mapping[str, Any]
) -> Tuple[Dict[str, Any], bool]:
    """
    Merge a set-parameters request (rclpy ``Parameter`` objects) into the ``current`` values.

    Returns ``(values, ours)``: the merged flat dict and whether any of the parameters is in the
    table (the others, e.g. ``use_sim_time``, are rclpy's). An undeclare (``PARAMETER_NOT_SET``)
    becomes ``None``, which the validator refuses.
    """
    values = dict(current)
    ours = False
    for p in parameters:
        if p.name in PARAMETERS_BY_NAME:
            values[p.name] = (
                None if p.type_ == ParameterType.PARAMETER_NOT_SET else plain_value(p.value)
            )
            ours = True
    return values, ours
