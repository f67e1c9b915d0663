"""ROS parameter descriptors shared by the nodes.

The nip parameters' descriptors come from the library's spec table
(:data:`nip_twin.params.SPECS`: description with units, allowed range), so a node and the
library never disagree on what is allowed; the library still validates every value.
"""

from __future__ import annotations

import math

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType


def nip_parameter_descriptor(spec, read_only: bool = False) -> ParameterDescriptor:
    """Descriptor of one :class:`nip_twin.params.Spec`."""
    d = ParameterDescriptor(name=spec.name, description=spec.description, read_only=read_only)
    if spec.choices:
        d.type = ParameterType.PARAMETER_STRING
        d.additional_constraints = "one of " + ", ".join(spec.choices)
    else:
        d.type = ParameterType.PARAMETER_DOUBLE
        d.additional_constraints = f"allowed {spec.range_text()} (checked by NipParameters)"
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low) if spec.low is not None else -math.inf,
            to_value=float(spec.high) if spec.high is not None else math.inf, step=0.0)]
    return d


def node_parameter_descriptor(name: str, default, description: str, rng=None, read_only: bool = True,
                              choices=None) -> ParameterDescriptor:
    """Descriptor of a node's own parameter; the type follows the default's Python type,
    ``rng`` = (low, high) sets a floating-point range, ``choices`` documents allowed strings."""
    d = ParameterDescriptor(name=name, description=description, read_only=read_only)
    if isinstance(default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(default, str):
        d.type = ParameterType.PARAMETER_STRING
        if choices:
            d.additional_constraints = "one of " + ", ".join(choices)
    elif isinstance(default, int):
        d.type = ParameterType.PARAMETER_INTEGER
    else:
        d.type = ParameterType.PARAMETER_DOUBLE
        if rng is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(rng[0]), to_value=float(rng[1]),
                                                         step=0.0)]
    return d
