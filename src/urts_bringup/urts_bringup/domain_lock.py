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

    def __init__(self, domain_id: str, part: str, holder: str):
        self.domain_id, self.part, self.holder = domain_id, part, holder
        super().__init__(
            f"ROS_DOMAIN_ID={domain_id} already runs the {part} part of a URTS mission on this host "
            f"({holder}); two missions on one domain would take each other's messages. Stop it, or give this one "
            f"another domain (--domain-id N)"
        )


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
    descriptors are closed: ``release``). Raises DomainInUse, holding nothing, if any is taken."""
    held: list[int] = []
    for part in sorted(set(parts)):
        fd, writable = _open(lock_path(domain_id, part, directory))
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            release(held + [fd])
            raise DomainInUse(domain_id, part, holder) from None
        if writable:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        held.append(fd)
    return held


def release(held: list[int]) -> None:
    for fd in held:
        os.close(fd)
