"""A run's messages as an MCAP file that rosbag2, rosbags, the mcap readers and Foxglove read (issue 11).

The messages are written as they came off the wire (CDR, ``message_encoding: cdr``), each channel with a
``ros2msg`` schema: the type's .msg text followed by every type it uses, each after a line of 80 ``=`` and a
``MSG: pkg/msg/Type`` line, the layout rosbag2's MCAP storage writes. Nothing is decoded or re-encoded, so
recording costs one copy per message. The .msg files are read from each package's share directory
(ament_index), where both the PyPI wheels and an apt-installed Jazzy keep them.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

#: Field types that are not messages (ROS 2 IDL primitives; a string may carry a bound: string<=10).
PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
SEPARATOR = "=" * 80


def msg_file(type_name: str) -> Path:
    """The .msg file of ``pkg/msg/Type`` in its package's share directory."""
    from ament_index_python.packages import get_package_share_directory

    package, kind, name = type_name.split("/")
    if kind != "msg":
        # an action's generated messages (Name_FeedbackMessage on its feedback topic) have no file, and their
        # names (with "_") are refused by the ROS 2 .msg parsers, mcap_ros2's among them: not recorded
        raise ValueError(f"{type_name}: only message types have a .msg file (actions and services are not read)")
    return Path(get_package_share_directory(package)) / "msg" / f"{name}.msg"


def field_types(text: str, package: str) -> list[str]:
    """The message types (``pkg/msg/Type``) of a .msg text's fields, in order; constants and primitives left out."""
    found = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        kind, name = line.split()[:2]
        if "=" in name:  # a constant: TYPE NAME=value
            continue
        kind = re.sub(r"\[.*\]$", "", kind)  # arrays: T[], T[3], T[<=3]
        kind = re.sub(r"<=\d+$", "", kind)  # bounded strings
        if kind in PRIMITIVES:
            continue
        pkg, _, short = kind.rpartition("/")
        found.append(f"{pkg.replace('/msg', '') or package}/msg/{short}")
    return found


def message_definition(type_name: str, read: Callable[[str], str] = lambda t: msg_file(t).read_text()) -> str:
    """The ros2msg schema text of ``type_name`` (``pkg/msg/Type``): its .msg text, then each type it uses."""
    texts: dict[str, str] = {}
    queue = [type_name]
    while queue:
        current = queue.pop(0)
        if current in texts:
            continue
        texts[current] = read(current).strip()
        queue.extend(field_types(texts[current], current.split("/")[0]))
    parts = [texts.pop(type_name)]
    parts += [f"{SEPARATOR}\nMSG: {name}\n{text}" for name, text in texts.items()]
    return "\n".join(parts) + "\n"


class McapRecording:
    """Raw messages into an MCAP stream: :meth:`add_topic` once per topic, :meth:`write` per message,
    :meth:`close` at the end (the summary section is written then: a file not closed needs recovery)."""

    def __init__(self, stream: BinaryIO, definition: Callable[[str], str] = message_definition):
        self.stream = stream
        self.definition = definition
        self.writer = Writer(stream, compression=CompressionType.ZSTD)
        self.writer.start(profile="ros2", library="urts")
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.sequence: dict[str, int] = {}  # per topic: the last message's sequence number, 1 for the first

    def add_topic(self, topic: str, type_name: str, qos_yaml: str = "") -> None:
        if topic in self.channels:
            return
        if type_name not in self.schemas:
            self.schemas[type_name] = self.writer.register_schema(
                name=type_name, encoding="ros2msg", data=self.definition(type_name).encode()
            )
        metadata = {"offered_qos_profiles": qos_yaml} if qos_yaml else {}
        self.channels[topic] = self.writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self.schemas[type_name], metadata=metadata
        )
        self.sequence[topic] = 0

    def write(self, topic: str, data: bytes, receive_time_ns: int, publish_time_ns: int | None = None) -> None:
        self.sequence[topic] += 1
        self.writer.add_message(
            self.channels[topic],
            log_time=receive_time_ns,
            data=bytes(data),
            publish_time=receive_time_ns if publish_time_ns is None else publish_time_ns,
            sequence=self.sequence[topic],
        )

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return dict(self.sequence)

    def close(self) -> None:
        self.writer.finish()
        self.stream.close()
