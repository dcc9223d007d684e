"""One mission per ROS domain and part on this host.

Two missions on one ``ROS_DOMAIN_ID`` see each other's nodes under the same names: each sim takes both missions'
commands, each controller both sims' measurements, and both runs end in nonsense (a UAV controller fed two
worlds' measurements diverged within seconds, decisions.md, session 18). With ROS_DOMAIN_ID 0 the default, two
users of one machine meet there easily. DDS discovery could tell, but a fresh participant takes 0.2-1.8 s to
see a running mission's nodes on a loaded 2-core host, so every start would wait that long and still guess.

A launcher instead holds an exclusive ``flock`` on one file per (domain, part) for its life: a second launcher
for the same part on the same domain fails at once, and the kernel drops the lock when the holder exits, even
on SIGKILL, so no stale lock outlives a run. Parts (``GROUND``, ``team_N``) are what ``--only`` starts: two
hosts of one mission (or two network namespaces on one machine) share the domain with different parts. Only
URTS launchers on this host are seen; other ROS nodes on the domain and missions on other hosts are not.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path


class DomainInUse(Exception):
    """Another process holds the lock of a (domain, part) this launcher was to start."""

    def __init__(self, domain_id: str, part: str, holder: str, free: int | None = None):
        self.domain_id, self.part, self.holder, self.free = domain_id, part, holder, free
        another = f"--domain-id {free} is free" if free is not None else "--domain-id N"
        super().__init__(
            f"ROS_DOMAIN_ID={domain_id} already runs the {part} part of a URTS mission on this host "
            f"({holder}); two missions on one domain would take each other's messages. Stop it, or give this one "
            f"another domain ({another})"
        )


#: Domains a free one is looked for in: ROS 2's range on Linux, where every participant's ports stay out of the
#: ephemeral port range (docs.ros.org, "The ROS_DOMAIN_ID")
SAFE_DOMAINS = range(0, 102)


def lock_path(domain_id: str, part: str, directory: Path | None = None) -> Path:
    return Path(directory or tempfile.gettempdir()) / f"urts-domain-{domain_id}-{part}.lock"


def _open(path: Path) -> tuple[int, bool]:
    """The lock file's descriptor (not inherited by children) and whether it is writable: another user's lock file
    opens read-only, which is enough to lock it."""
    try:
        return os.open(path, os.O_RDWR | os.O_CREAT, 0o666), True
    except PermissionError:
        return os.open(path, os.O_RDONLY), False


def _holder(fd: int) -> str:
    os.lseek(fd, 0, os.SEEK_SET)
    text = os.read(fd, 200).decode(errors="replace").strip()
    return f"launcher pid {text}" if text else "another launcher"


def lock_domain(domain_id: str, parts, directory: Path | None = None) -> list[int]:
    """Lock every part of ``parts`` on ``domain_id`` for as long as this process lives (or until the returned
    descriptors are closed: ``release``). Raises DomainInUse, holding nothing and naming a free domain, if any
    part is taken."""
    parts = sorted(set(parts))
    try:
        return _lock(domain_id, parts, directory)
    except DomainInUse as taken:
        raise DomainInUse(taken.domain_id, taken.part, taken.holder, free_domain(parts, directory)) from None


def free_domain(parts, directory: Path | None = None) -> int | None:
    """The first of SAFE_DOMAINS where no launcher runs any of ``parts`` on this host now (None: none is)."""
    for domain_id in SAFE_DOMAINS:
        try:
            release(_lock(str(domain_id), parts, directory, record_holder=False))
        except DomainInUse:
            continue
        return domain_id
    return None


def _lock(domain_id: str, parts, directory: Path | None, record_holder: bool = True) -> list[int]:
    """Lock every part or none; ``record_holder``: write this process's pid into each file (a lock only tried, to
    find a free domain, leaves the files as they were)."""
    held: list[int] = []
    for part in parts:
        fd, writable = _open(lock_path(domain_id, part, directory))
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            release(held + [fd])
            raise DomainInUse(domain_id, part, holder) from None
        if writable and record_holder:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        held.append(fd)
    return held


def release(held: list[int]) -> None:
    for fd in held:
        os.close(fd)
