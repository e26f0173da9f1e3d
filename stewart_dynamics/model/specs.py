"""
The parameter specs: what a parameter is, and the one checked-number and value coercion.

A :class:`ParameterSpec` names one parameter (ROS name, kind, default, units and frame in its
description, range, read-only); the tables built from specs are the model's
(:data:`stewart_dynamics.model.parameters.PARAMETER_SPECS`) and the node's
(:data:`stewart_dynamics.feedforward.config.ALL_PARAMETERS`). :func:`coerce_value` checks one value
against its spec, :func:`checked_number` one number against bounds; every error is a
:class:`ParameterError` that names the parameter and the rule.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np

__all__ = ['ParameterError', 'ParameterSpec', 'format_range', 'checked_number', 'coerce_value']


class ParameterError(ValueError):
    """An invalid parameter value; ``parameter`` names it, the message states the broken rule."""

    def __init__(self, parameter: str, message: str):
        super().__init__(f"parameter '{parameter}': {message}")
        self.parameter = parameter
        self.reason = message


@dataclass(frozen=True)
class ParameterSpec:
    """
    One parameter of the one parameter table: name, kind, default, units, range, documentation.

    ``kind`` is one of ``double``, ``double_array``, ``string``, ``string_array``, ``integer``,
    ``bool``. ``length`` is the required array length (``None`` for scalars). ``min_value`` /
    ``max_value`` bound every element (inclusive unless ``exclusive_min``). ``read_only``: fixed at
    start-up (e.g. a QoS depth). ``choices``: the admissible values of a ``string``.
    ``description`` states units and frame. The same spec drives the
    ROS descriptor, the validator (:func:`coerce_value`), the loader and the docs table.
    """

    name: str
    kind: str
    default: Any
    description: str
    length: int | None = None
    min_value: float | None = None
    max_value: float | None = None
    exclusive_min: bool = False
    read_only: bool = False
    choices: tuple[str, ...] | None = None

    @property
    def range_text(self) -> str:
        """Human-readable range, e.g. ``(0, inf)``; empty if unbounded."""
        return format_range(self.min_value, self.max_value, self.exclusive_min)


def format_range(
    min_value: float | None, max_value: float | None, exclusive_min: bool = False
) -> str:
    """Format the admissible range, e.g. ``(0, inf)`` or ``[1, 100000]``; '' if unbounded."""
    if min_value is None and max_value is None:
        return ''
    lo = '-inf' if min_value is None else f'{min_value:g}'
    hi = 'inf' if max_value is None else f'{max_value:g}'
    left = '(' if exclusive_min or min_value is None else '['
    right = ')' if max_value is None else ']'
    return f'{left}{lo}, {hi}{right}'


def _yaml_float(text: str) -> str:
    """Return ``text`` (a float as a string, e.g. ``'5e-05'``) as YAML 1.1 reads a float."""
    mantissa, _, exponent = text.strip().lower().partition('e')
    if exponent and '.' not in mantissa:
        return f'{mantissa}.0e{exponent}'
    return text


def checked_number(
    name: str,
    value: Any,
    where: str = '',
    min_value: float | None = None,
    max_value: float | None = None,
    exclusive_min: bool = False,
) -> float:
    """
    Return ``value`` as a finite float within the bounds, or raise :class:`ParameterError`.

    The one checked-number helper (parameters, node settings, command-line arguments). Integers are
    accepted (a YAML ``0`` for ``0.0``), booleans and strings are not. ``where`` prefixes the rule
    (e.g. ``'element 1 '``); ``name`` is the parameter (or option) the error names.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        hint = ''
        if isinstance(value, str):
            try:
                float(value)
                hint = (' (YAML 1.1 reads a number without a decimal point before its exponent '
                        f'as text: write {_yaml_float(value)})')
            except ValueError:
                pass
        raise ParameterError(name, f'{where}must be a number, got {value!r}{hint}')
    f = float(value)
    if not math.isfinite(f):
        raise ParameterError(name, f'{where}must be finite, got {value!r}')
    if min_value is not None:
        if exclusive_min and not f > min_value:
            raise ParameterError(name, f'{where}must be > {min_value:g}, got {f:g}')
        if not exclusive_min and not f >= min_value:
            raise ParameterError(name, f'{where}must be >= {min_value:g}, got {f:g}')
    if max_value is not None and not f <= max_value:
        raise ParameterError(name, f'{where}must be <= {max_value:g}, got {f:g}')
    return f


def coerce_value(spec: ParameterSpec, value: Any) -> Any:
    """
    Check one value against its spec; return it in canonical form (float, int, bool, str or list).

    A YAML or ROS integer where a double is expected (``0`` for ``0.0``) is accepted and converted:
    it is exact, and refusing it is the classic ROS 2 trap. Booleans are refused where a number is
    expected. Raises :class:`ParameterError` naming the parameter and the rule.
    """
    name = spec.name
    if spec.kind == 'string':
        if not isinstance(value, str):
            raise ParameterError(name, f'must be a string, got {type(value).__name__}')
        if spec.choices is not None and value not in spec.choices:
            allowed = ', '.join(repr(c) for c in spec.choices)
            raise ParameterError(name, f'must be one of {allowed}, got {value!r}')
        return value
    if spec.kind == 'bool':
        if not isinstance(value, (bool, np.bool_)):
            raise ParameterError(name, f'must be true or false, got {value!r}')
        return bool(value)
    if spec.kind == 'integer':
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise ParameterError(name, f'must be an integer, got {value!r}')
        checked_number(name, value, '', spec.min_value, spec.max_value, spec.exclusive_min)
        return int(value)
    if spec.kind == 'string_array':
        if isinstance(value, str) or not isinstance(value, (list, tuple)):
            raise ParameterError(name, f'must be a list of {spec.length} strings')
        if len(value) != spec.length:
            raise ParameterError(name, f'must have {spec.length} entries, got {len(value)}')
        if not all(isinstance(v, str) and v for v in value):
            raise ParameterError(name, 'every entry must be a non-empty string')
        if len(set(value)) != len(value):
            raise ParameterError(name, 'entries must be distinct')
        return list(value)

    def number(v: Any, where: str) -> float:
        return checked_number(name, v, where, spec.min_value, spec.max_value, spec.exclusive_min)

    if spec.kind == 'double':
        if isinstance(value, (list, tuple, np.ndarray)):
            raise ParameterError(name, 'must be a single number, not a list')
        return number(value, '')
    if spec.kind == 'double_array':
        if isinstance(value, np.ndarray):
            value = value.reshape(-1).tolist()
        if isinstance(value, str) or not isinstance(value, (list, tuple)):
            raise ParameterError(name, f'must be a list of {spec.length} numbers')
        if len(value) != spec.length:
            raise ParameterError(name, f'must have {spec.length} numbers, got {len(value)}')
        return [number(v, f'element {k} ') for k, v in enumerate(value)]
    raise AssertionError(f'unknown parameter kind {spec.kind}')  # pragma: no cover - static table
