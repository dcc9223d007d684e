"""Node parameters declared from the core dataclass that owns their defaults (one home per default).

A field is a parameter when it is made by :func:`parameter` (its metadata carries a ``doc``); other fields are
not. A field whose None means "off" names how a parameter says so (ROS parameters have no None) with
``off=OFF_AT_OR_BELOW_ZERO`` (or ``OFF_BELOW_ZERO``): the value declared for None, and which values read back as
None. A numeric field names the values it may take with a :class:`Range` (the descriptor's range: ROS refuses any
other). A ``dynamic`` field may be set while the node runs (the node's own callback takes the new value); every
other one is read-only. rclpy is imported by the caller's node only.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, replace

#: "Off" (None) is declared as 0 and read back from any value <= 0 (e.g. a threshold that 0 would disable anyway).
OFF_AT_OR_BELOW_ZERO = (0.0, lambda value: value <= 0.0)
#: "Off" (None) is declared as -1 and read back from any negative value (0 is a valid setting).
OFF_BELOW_ZERO = (-1.0, lambda value: value < 0.0)


@dataclass(frozen=True)
class Range:
    """The values a numeric parameter may take (a ROS node declares it as its descriptor's range)."""

    low: float
    high: float
    integer: bool = False


def parameter(default=MISSING, doc: str = "", limits: Range | None = None, *, dynamic: bool = False, off=None):
    """A dataclass field that a node declares as its parameter (:func:`declare_dataclass`).

    Parameters
    ----------
    default
        The field's default (none: the field must be given).
    doc : str
        The parameter's description, with its unit.
    limits : Range, optional
        The values a number may take.
    dynamic : bool
        Settable while the node runs; otherwise read-only.
    off : tuple, optional
        How a None ("off") is declared and read back: ``OFF_AT_OR_BELOW_ZERO`` or ``OFF_BELOW_ZERO``.
    """
    if not doc:
        raise ValueError("a parameter needs its doc")
    metadata = {"doc": doc}
    if limits is not None:
        metadata["range"] = limits
    if dynamic:
        metadata["dynamic"] = True
    if off is not None:
        metadata["off"] = off
    return field(default=default, metadata=metadata)


def names_field(doc: str):
    """A dataclass field for a parameter that lists names (namespaces), documented by ``doc``.

    Its default is one empty name, which means none: a ROS parameter cannot tell the type of an empty list. The
    reader skips empty names."""
    return parameter(("",), doc)


def _ranges(limits: Range | None) -> dict:
    """The ParameterDescriptor fields of ``limits`` (none without)."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange

    if limits is None:
        return {}
    if limits.integer:
        return {"integer_range": [IntegerRange(from_value=int(limits.low), to_value=int(limits.high), step=1)]}
    return {"floating_point_range": [FloatingPointRange(from_value=float(limits.low), to_value=float(limits.high))]}


def declare_dataclass(node, cls, prefix: str = "", defaults=None):
    """Declare one parameter per documented field of ``cls`` and return ``cls`` with their values
    (overrides from the command line or a launch file included).

    The defaults are the fields' own, or those of ``defaults``, an instance of ``cls`` (a kind's or a scenario's
    values); its undocumented fields are kept as they are."""
    from rcl_interfaces.msg import ParameterDescriptor

    values = {}
    for f in fields(cls):
        doc = f.metadata.get("doc")
        if doc is None:
            continue
        if defaults is not None:
            default = getattr(defaults, f.name)
        else:
            default = f.default if f.default is not MISSING else f.default_factory()
        off = f.metadata.get("off")
        if off is not None and default is None:
            default = off[0]
        descriptor = ParameterDescriptor(
            description=doc, read_only=not f.metadata.get("dynamic", False), **_ranges(f.metadata.get("range"))
        )
        value = node.declare_parameter(prefix + f.name, default, descriptor).value
        values[f.name] = None if off is not None and off[1](value) else value
    return cls(**values) if defaults is None else replace(defaults, **values)
