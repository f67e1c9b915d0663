"""ROS parameter descriptors and checks shared by the nodes.

The nip parameters' descriptors come from the library's spec table
(:data:`nip_twin.params.SPECS`: description with units, allowed range), so a node and the
library never disagree on what is allowed; the library still validates every value.

A node's own parameters are tables ``name -> (default, description, (low, high) or None)``
(:mod:`nip_twin.nodes._parameters` holds them all), declared and checked at start by :func:`declare_node_parameters`: the descriptor carries the
range (rclpy refuses values outside it, NaN included, before any callback) and
``additional_constraints`` states what is allowed in words (``ros2 param describe`` shows it);
the check after declaring catches what a closed rclpy range lets through (an open lower
bound, an infinite upper bound, a string outside its choices).

:class:`CheckedNode` is the nodes' base class: at start it refuses parameter overrides the
node does not declare (a typo such as ``-p speed_mmp:=500.0`` would otherwise be ignored
silently by rclpy), and at run time it words rclpy's refusals of a wrong type or an unknown
name with the parameter's name, value and what is allowed.
"""

from __future__ import annotations

import difflib
import functools
import math
import sys

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.node import Node
from rclpy.parameter import Parameter

from nip_twin.nodes._parameters import INT_MAX, all_node_parameter_names
from nip_twin.params import ParameterError

__all__ = ["INT_MAX", "nip_parameter_descriptor", "node_parameter_descriptor", "check_node_parameter",
           "declare_node_parameters", "allowed_text", "CheckedNode"]


def _interval(low, high, low_open=False) -> str:
    return f"{'(' if low_open else '['}{low:g}, {high:g}]"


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
                              choices=None, low_open: bool = False) -> ParameterDescriptor:
    """Descriptor of a node's own parameter; the type follows the default's Python type,
    ``rng`` = (low, high) sets a floating-point or integer range (``low_open``: low itself is
    not allowed), ``choices`` the allowed strings."""
    d = ParameterDescriptor(name=name, description=description, read_only=read_only)
    if isinstance(default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(default, str):
        d.type = ParameterType.PARAMETER_STRING
        if choices:
            d.additional_constraints = "one of " + ", ".join(choices)
    elif isinstance(default, (list, tuple)):
        d.type = ParameterType.PARAMETER_STRING_ARRAY
    elif isinstance(default, int):
        d.type = ParameterType.PARAMETER_INTEGER
        if rng is not None:
            d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]), step=1)]
            d.additional_constraints = "allowed " + _interval(*rng, low_open)
    else:
        d.type = ParameterType.PARAMETER_DOUBLE
        if rng is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(rng[0]), to_value=float(rng[1]),
                                                         step=0.0)]
            d.additional_constraints = "allowed " + _interval(*rng, low_open)
    return d


def check_node_parameter(name: str, value, description: str, rng=None, choices=None,
                         low_open: bool = False) -> None:
    """Raise :class:`ParameterError` naming the parameter, its value and what is allowed,
    unless ``value`` is finite and inside ``rng`` (and above low if ``low_open``) or one of
    ``choices``."""
    if choices and value not in choices:
        raise ParameterError(f"parameter '{name}' = {value!r} is not allowed: one of "
                             f"{', '.join(repr(c) for c in choices)} ({description})")
    if rng is None:
        return
    low, high = rng
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
          and (low < value if low_open else low <= value) and value <= high)
    if not ok:
        raise ParameterError(f"parameter '{name}' = {value!r} is out of range: allowed "
                             f"{_interval(low, high, low_open)} ({description})")


def declare_node_parameters(node: Node, table: dict, choices: dict | None = None, read_only: bool = True,
                            open_low: frozenset | set = frozenset()) -> None:
    """Declare ``table`` (name -> (default, description, (low, high) or None)) on ``node``
    and check each value (:func:`check_node_parameter`); ``open_low``: names whose lower
    bound itself is not allowed."""
    choices = choices or {}
    for name, (default, desc, rng) in table.items():
        node.declare_parameter(name, default, node_parameter_descriptor(
            name, default, desc, rng, read_only=read_only, choices=choices.get(name),
            low_open=name in open_low))
    for name, (_, desc, rng) in table.items():
        check_node_parameter(name, node.get_parameter(name).value, desc, rng, choices.get(name),
                             name in open_low)


def allowed_text(d: ParameterDescriptor) -> str:
    """What a descriptor allows, in words: type and range or choices."""
    text = Parameter.Type(d.type).name.lower()
    if d.additional_constraints:
        return f"{text}, {d.additional_constraints}"
    if d.floating_point_range:
        r = d.floating_point_range[0]
        return f"{text} in {_interval(r.from_value, r.to_value)}"
    if d.integer_range:
        r = d.integer_range[0]
        return f"{text} in {_interval(r.from_value, r.to_value)}"
    return text


def _command_line_parameter_names(argv) -> set:
    """Names given with ``-p``/``--param NAME:=VALUE`` (or ``NODE:NAME:=VALUE``) in the
    ``--ros-args`` sections of ``argv``."""
    names, in_ros = set(), False
    for i, arg in enumerate(argv):
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg in ("-p", "--param") and i + 1 < len(argv):
            names.add(argv[i + 1].split(":=", 1)[0].rsplit(":", 1)[-1])
    return names


def _destroy_refused(node: Node) -> None:
    """Destroy a node whose constructor raised; one refused inside rclpy's own ``Node.__init__``
    lacks some of its parts, so then only its rcl node is destroyed."""
    try:
        node.destroy_node()
    except AttributeError:
        node.handle.destroy_when_not_in_use()


class CheckedNode(Node):
    """rclpy Node with the parameter checks described in the module docstring.

    A node whose construction is refused (a bad parameter raises in ``__init__``) destroys
    its rcl node before the exception leaves the constructor. Left to the garbage collector,
    the half-built node's DDS participant would be finalised at some later moment while the
    finalising thread holds the GIL; Fast DDS then waits for its listener thread, which waits
    for the GIL: a livelock (seen in a test run that constructs hundreds of refused nodes)."""

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        init = cls.__dict__.get("__init__")
        if init is None:
            return

        @functools.wraps(init)
        def checked_init(self, *args, **kw):
            try:
                init(self, *args, **kw)
            except BaseException:
                built = getattr(self, "_Node__node", None) is not None      # rclpy's rcl node exists
                if built and not getattr(self, "_CheckedNode__refused", False):
                    self.__refused = True          # outermost wrapper of a subclass chain only once
                    _destroy_refused(self)
                raise

        cls.__init__ = checked_init

    def refuse_unknown_overrides(self, argv=None) -> None:
        """Raise :class:`ParameterError` for a parameter override this node does not declare.

        Overrides come from the command line (``-p``), the node's own section of a parameter
        file, the ``/**`` section, and the constructor. A ``/**`` section is shared by every
        node a file configures, so a name there that another nip_twin node declares is let
        through (a launch may give one file to all nodes); every other undeclared name is an
        error. Call after declaring every parameter. ``argv``: the process's command line
        (default ``sys.argv``, what ``rclpy.init`` reads).
        """
        declared = set(self.list_parameters([], 0).names)
        # rclpy keeps the overrides meant for this node in Node._parameter_overrides (no public getter)
        unknown = sorted(set(self._parameter_overrides) - declared)
        if not unknown:
            return
        on_command_line = _command_line_parameter_names(sys.argv if argv is None else argv)
        shared = all_node_parameter_names()
        unknown = [n for n in unknown if n in on_command_line or n not in shared]
        if not unknown:
            return
        hints = []
        for n in unknown:
            close = difflib.get_close_matches(n, declared, n=1)
            hints.append(f"'{n}'" + (f" (did you mean '{close[0]}'?)" if close else ""))
        raise ParameterError(
            f"unknown parameter(s) {', '.join(hints)} given to {self.get_fully_qualified_name()} "
            f"(command line or parameter file); known: {', '.join(sorted(declared))}")

    def set_parameters_atomically(self, parameter_list) -> SetParametersResult:
        """rclpy's, with refusals that name the parameter: an unknown name (rclpy's message
        lists none of them) and a wrong type (rclpy's names neither parameter nor value).
        The parameter services (set_parameters, set_parameters_atomically) come through here."""
        unknown = [p.name for p in parameter_list if not self.has_parameter(p.name)]
        if unknown:
            raise ParameterNotDeclaredException(unknown)
        result = super().set_parameters_atomically(parameter_list)
        if not result.successful and result.reason.startswith("Wrong parameter type"):
            wrong = [p for p in parameter_list if p.type_.value != self.describe_parameter(p.name).type
                     and not self.describe_parameter(p.name).dynamic_typing]
            if wrong:
                p = wrong[0]
                d = self.describe_parameter(p.name)
                hint = (f" (write {float(p.value)!r})" if p.type_ == Parameter.Type.INTEGER
                        and d.type == ParameterType.PARAMETER_DOUBLE else "")
                result.reason = (f"parameter '{p.name}' = {p.value!r} has type {p.type_.name.lower()}: "
                                 f"must be {allowed_text(d)}{hint}")
        return result
