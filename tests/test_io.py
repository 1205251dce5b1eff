"""Atomic writes: fsynced, ordinary permissions without touching the umask, and no leftovers of
a writer that was killed mid-save."""

import os
import signal
import subprocess
import sys

import pytest

from meancrft_rl import io
from meancrft_rl.io import atomic_path, atomic_write_text

KILLED_WRITER = """
import sys, time
from meancrft_rl.io import atomic_path
with atomic_path(sys.argv[1], suffix=".pt") as tmp:
    tmp.write_bytes(b"x" * 100_000)
    print("writing", flush=True)
    time.sleep(60)
"""


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_a_save_killed_mid_write_leaves_nothing_after_the_next_save(tmp_path):
    target = tmp_path / "model.pt"
    for _ in range(3):
        proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(target)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "writing"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    # SIGKILL gives a writer no chance to clean up; each new save removed the previous leftover.
    assert len(leftovers(tmp_path)) == 1 and not target.exists()
    atomic_write_text(target, "saved")
    assert target.read_text() == "saved" and leftovers(tmp_path) == []


def test_a_live_writers_temporary_file_is_not_removed(tmp_path):
    target = tmp_path / "metrics.csv"
    with atomic_path(target) as tmp:
        tmp.write_text("mine")
        atomic_write_text(target, "someone else")  # this process is alive: its file stays
        assert tmp.exists()
    assert target.read_text() == "mine"


def test_the_file_and_its_folder_are_fsynced_before_and_after_the_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(io.os, "fsync", lambda fd: (events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}"))),
                                                     real_fsync(fd)))
    monkeypatch.setattr(io.os, "replace", lambda a, b: (events.append(("replace", str(b))), real_replace(a, b)))
    atomic_write_text(tmp_path / "a.txt", "data")
    kinds = [kind for kind, _ in events]
    assert kinds == ["fsync", "replace", "fsync"]
    assert os.path.basename(events[0][1]).startswith(".a.txt.") and events[2][1] == str(tmp_path)


def test_permissions_follow_the_umask_which_is_never_changed(tmp_path, monkeypatch):
    mask = os.umask(0o027)
    monkeypatch.setattr(io.os, "umask", lambda *a: pytest.fail("atomic writes must not change the process umask"))
    try:
        atomic_write_text(tmp_path / "a.txt", "data")
    finally:
        monkeypatch.undo()
        os.umask(mask)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o640
