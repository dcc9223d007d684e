"""Node parameters declared from the core dataclass that owns their defaults (one home per default).

A field documents itself as a parameter with ``field(default=..., metadata={"doc": "..."})``; fields without a
``doc`` are not parameters. rclpy is imported by the caller's node only.
"""

from __future__ import annotations

from dataclasses import MISSING, fields


def declare_dataclass(node, cls, prefix: str = ""):
    """Declare one read-only parameter per documented field of ``cls`` (default: the field's), and return ``cls``
    built from their values (overrides from the command line or a launch file included)."""
    from rcl_interfaces.msg import ParameterDescriptor

    values = {}
    for f in fields(cls):
        doc = f.metadata.get("doc")
        if doc is None:
            continue
        default = f.default if f.default is not MISSING else f.default_factory()
        descriptor = ParameterDescriptor(description=doc, read_only=True)
        values[f.name] = node.declare_parameter(prefix + f.name, default, descriptor).value
    return cls(**values)
