"""core of `urts_bringup.domain_lock`: one launcher per (domain, part) on a host, released with its process."""

import os
import signal
import subprocess
import sys

import pytest

from urts_bringup.domain_lock import DomainInUse, lock_domain, lock_path, release


def test_a_second_lock_of_a_part_fails_naming_the_holder_and_other_parts_and_domains_are_free(tmp_path):
    held = lock_domain("42", ["ground", "team_1"], tmp_path)
    with pytest.raises(DomainInUse, match=f"ROS_DOMAIN_ID=42 already runs the team_1 part .*pid {os.getpid()}"):
        lock_domain("42", ["team_1"], tmp_path)
    others = lock_domain("42", ["team_2"], tmp_path) + lock_domain("43", ["ground", "team_1"], tmp_path)
    release(held + others)
    release(lock_domain("42", ["ground", "team_1"], tmp_path))  # free again once released


def test_a_lock_that_fails_on_one_part_holds_none(tmp_path):
    taken = lock_domain("7", ["team_1"], tmp_path)
    with pytest.raises(DomainInUse):
        lock_domain("7", ["ground", "team_1", "team_2"], tmp_path)
    release(lock_domain("7", ["ground", "team_2"], tmp_path))  # "ground" was locked first, and let go
    release(taken)


def test_the_lock_dies_with_its_process_even_on_sigkill(tmp_path):
    code = (
        "import sys, time; from pathlib import Path; from urts_bringup.domain_lock import lock_domain; "
        f"lock_domain('9', ['ground'], Path({str(tmp_path)!r})); print('locked', flush=True); time.sleep(60)"
    )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(DomainInUse, match=f"pid {holder.pid}"):
            lock_domain("9", ["ground"], tmp_path)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert lock_path("9", "ground", tmp_path).exists()  # the file stays; its lock does not
    release(lock_domain("9", ["ground"], tmp_path))


def test_children_do_not_inherit_the_lock(tmp_path):
    """A node process that outlives its launcher must not keep the domain locked."""
    held = lock_domain("11", ["ground"], tmp_path)
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        release(held)
        release(lock_domain("11", ["ground"], tmp_path))
    finally:
        child.kill()
        child.wait()


def test_the_refusal_names_the_first_domain_free_of_every_part(tmp_path):
    held = lock_domain("0", ["ground"], tmp_path) + lock_domain("1", ["team_1"], tmp_path)
    try:
        with pytest.raises(DomainInUse, match=r"\(--domain-id 2 is free\)") as refused:
            lock_domain("0", ["ground", "team_1"], tmp_path)
        assert refused.value.free == 2
        release(lock_domain("2", ["ground", "team_1"], tmp_path))  # and it is
    finally:
        release(held)
