"""
ROS parameter declarations of the feedforward node, generated from the one parameter table.

Every :class:`~stewart_dynamics.core.parameters.ParameterSpec` of
:data:`~stewart_dynamics.feedforward.config.ALL_PARAMETERS` becomes one ``ParameterDescriptor``
(:func:`descriptor`): the description with units, a ``FloatingPointRange`` / ``IntegerRange`` for
bounded scalars, ``read_only``, the array length and element range as ``additional_constraints``
text, and ``dynamic_typing`` for doubles so that a YAML integer (``0`` for ``0.0``) is accepted
(the batch validator, :meth:`~stewart_dynamics.feedforward.config.FeedforwardConfig.from_values`,
converts it). :func:`declare_parameters` declares the table on a node and refuses unknown names in
the parameter overrides; :func:`proposed_values` merges a set-parameters request into the current
values. Validation itself lives in the pure layer: nothing here decides what is valid.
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

from stewart_dynamics.core.parameters import NODE_NAME, ParameterError, ParameterSpec
from stewart_dynamics.feedforward.config import ALL_PARAMETERS, PARAMETERS_BY_NAME, plain_value

__all__ = [
    'RCLPY_PARAMETER_PREFIXES',
    'descriptor',
    'declare_parameters',
    'unknown_overrides',
    'proposed_values',
]

#: Parameters that rclpy itself handles (never refused as unknown overrides).
RCLPY_PARAMETER_PREFIXES = ('use_sim_time', 'qos_overrides.', 'start_type_description_service')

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


def unknown_overrides(names: Iterable[str]) -> List[str]:
    """Return the sorted ``names`` that are neither in the table nor handled by rclpy."""
    return sorted(
        n
        for n in names
        if n not in PARAMETERS_BY_NAME and not n.startswith(RCLPY_PARAMETER_PREFIXES)
    )


def declare_parameters(
    node: Node, specs: Sequence[ParameterSpec] = ALL_PARAMETERS
) -> Dict[str, Any]:
    """
    Declare every spec on ``node`` with its descriptor; return ``{name: value}`` (plain Python).

    The values are the parameter file's and command line's overrides, else the defaults. Raises
    :class:`~stewart_dynamics.core.parameters.ParameterError` naming the parameter for an override
    rclpy refuses (wrong type, out of range) or an override whose name is not in the table (a typo
    would otherwise be ignored).
    """
    values: Dict[str, Any] = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ParameterError(spec.name, str(exc)) from None
        values[spec.name] = plain_value(param.value)
    unknown = unknown_overrides(getattr(node, '_parameter_overrides', {}))
    if unknown:
        raise ParameterError(
            unknown[0],
            f'unknown parameter for {NODE_NAME} (a typo?); known: '
            + ', '.join(s.name for s in specs),
        )
    return values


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
