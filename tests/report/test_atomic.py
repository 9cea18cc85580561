"""Files complete or absent, a run's files as one set, and what a fault or a kill leaves
(mimic/report/atomic.py)."""

from __future__ import annotations

import errno
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from mimic.errors import OutputError
from mimic.report.atomic import OutputSet, atomic_open, recover, verify_set, write_text

ROOT = Path(__file__).resolve().parents[2]


def write_set(folder, stem, generation, csv_bytes=1000):
    with OutputSet(folder, stem) as files:
        names = [f"{stem}.csv", f"{stem}_A.png"]
        files.path(names[0]).write_text(f"gen {generation}\n" + "x" * csv_bytes)
        files.path(names[1]).write_bytes(b"png %d" % generation)
        document = {"generation": generation, "files": names, "manifest": {n: files.digest(n) for n in names}}
        files.path(f"{stem}.json").write_text(json.dumps(document))


def generation_of(folder, stem):
    document = json.loads((Path(folder) / f"{stem}.json").read_text())
    assert (Path(folder) / f"{stem}.csv").read_text().startswith(f"gen {document['generation']}\n")
    return document["generation"]


def leftovers(folder):
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))


def test_a_set_is_committed_whole_and_replaces_the_previous_one(tmp_path):
    write_set(tmp_path, "deck", 1)
    write_set(tmp_path, "deck", 2)
    assert generation_of(tmp_path, "deck") == 2 and verify_set(tmp_path, "deck") == [] and leftovers(tmp_path) == []


def test_files_get_the_usual_permissions(tmp_path):
    old = os.umask(0o027)
    try:
        write_set(tmp_path, "deck", 1)
        write_text(tmp_path / "one.txt", "x")
    finally:
        os.umask(old)
    for name in ("deck.csv", "deck.json", "one.txt"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o640


def test_a_failure_while_writing_leaves_the_previous_set_and_no_temporary(tmp_path):
    write_set(tmp_path, "deck", 1)
    with pytest.raises(RuntimeError):
        with OutputSet(tmp_path, "deck") as files:
            files.path("deck.csv").write_text("gen 2\n")
            raise RuntimeError("killed halfway")
    assert generation_of(tmp_path, "deck") == 1 and leftovers(tmp_path) == []


def test_a_full_disk_is_a_clear_error_and_changes_nothing(tmp_path, monkeypatch):
    write_set(tmp_path, "deck", 1)

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError, match="no space left"):
        write_set(tmp_path, "deck", 2)
    with pytest.raises(OutputError, match="no space left"):
        write_text(tmp_path / "deck.json", "{}")
    monkeypatch.undo()
    assert generation_of(tmp_path, "deck") == 1 and leftovers(tmp_path) == []


def test_a_read_only_file_system_is_a_clear_error(tmp_path, monkeypatch):
    import tempfile

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkdtemp", read_only)
    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    with pytest.raises(OutputError, match="read-only"):
        write_set(tmp_path, "deck", 1)
    with pytest.raises(OutputError, match="read-only"):
        write_text(tmp_path / "x.csv", "1")


def test_a_directory_in_the_way_is_a_clear_error(tmp_path):
    write_set(tmp_path, "deck", 1)
    (tmp_path / "deck_A.png").unlink()
    (tmp_path / "deck_A.png").mkdir()
    with pytest.raises(OutputError, match="directory is in the way"):
        write_set(tmp_path, "deck", 2)
    with pytest.raises(OutputError, match="directory is in the way"):
        with atomic_open(tmp_path / "deck_A.png", "wb") as handle:
            handle.write(b"x")
    assert generation_of(tmp_path, "deck") == 1 and leftovers(tmp_path) == []


def test_a_vanished_folder_is_made_again(tmp_path):
    folder = tmp_path / "out"
    write_set(folder, "deck", 1)
    for p in folder.iterdir():
        p.unlink()
    folder.rmdir()
    write_set(folder, "deck", 2)
    assert generation_of(folder, "deck") == 2


def test_an_unwritable_path_is_a_clear_error(tmp_path):
    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(OutputError):
        write_set(tmp_path / "file" / "out", "deck", 1)
    with pytest.raises(OutputError):
        write_text(tmp_path / "file" / "x.csv", "1")


def test_recovery_finishes_a_committed_set_and_drops_stale_temporaries(tmp_path):
    write_set(tmp_path, "deck", 1)
    staging = tmp_path / ".deck.abc123.set.tmp"
    staging.mkdir()
    (staging / "deck.csv").write_text("gen 2\n")
    (staging / "deck.json").write_text(json.dumps({"generation": 2, "files": ["deck.csv"]}))
    (tmp_path / ".deck.commit").write_text(json.dumps({"staging": staging.name, "files": ["deck.csv", "deck.json"],
                                                       "dropped": ["deck_A.png"]}))
    (tmp_path / ".deck.csv.k3j2h1.tmp").write_text("a killed single-file write")
    (tmp_path / ".deck.zzz999.set.tmp").mkdir()  # an uncommitted staging folder
    (tmp_path / ".other.csv.k3j2h1.tmp").write_text("another deck's: not ours")
    recover(tmp_path, "deck")
    assert generation_of(tmp_path, "deck") == 2 and not (tmp_path / "deck_A.png").exists()
    assert leftovers(tmp_path) == [".other.csv.k3j2h1.tmp"]


WRITER = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {root!r})
    from mimic.report.atomic import OutputSet
    folder, start = sys.argv[1], int(sys.argv[2])
    for generation in range(start, start + 1000):
        with OutputSet(folder, "deck") as files:
            names = ["deck.csv", "deck_A.png", "deck_B.png"]
            files.path("deck.csv").write_text("gen %d\\n" % generation + "1.0,2.0\\n" * 200000)
            for name in names[1:]:
                files.path(name).write_bytes(b"png %d " % generation * 10000)
            doc = {{"generation": generation, "files": names, "manifest": {{n: files.digest(n) for n in names}}}}
            files.path("deck.json").write_text(json.dumps(doc))
        print(generation, flush=True)
""")


def test_sigkill_at_random_moments_leaves_the_previous_set_or_the_new_one_complete(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(WRITER.format(root=str(ROOT)))
    folder = tmp_path / "out"
    write_set(folder, "deck", 0)
    rng = random.Random(16)
    committed, start = 0, 1
    for kill in range(5):
        process = subprocess.Popen([sys.executable, str(script), str(folder), str(start)], stdout=subprocess.PIPE, text=True)
        time.sleep(rng.uniform(0.15, 0.9))
        process.send_signal(signal.SIGKILL)
        out, _ = process.communicate(timeout=30)
        done = [int(g) for g in out.split()]
        committed = done[-1] if done else committed
        being_written = start + len(done)
        # The set is whole (after the recovery every reader and writer does first) and is
        # the last committed one or the one being written when the kill came.
        assert verify_set(folder, "deck") == [], kill
        assert generation_of(folder, "deck") in (committed, being_written), kill
        committed = generation_of(folder, "deck")
        start = being_written + 10
    write_set(folder, "deck", start)
    assert leftovers(folder) == []


# --------------------------------------------------------------------------- what is at the path


def test_a_write_goes_through_a_symlink_to_its_target(tmp_path):
    (tmp_path / "real").mkdir()
    link = tmp_path / "out.json"
    link.symlink_to(tmp_path / "real" / "data.json")
    write_text(link, "one\n")
    write_text(link, "two\n")
    assert link.is_symlink() and (tmp_path / "real" / "data.json").read_text() == "two\n"


def test_a_fifo_is_written_in_place_and_stays_a_fifo(tmp_path):
    import stat
    import threading

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_text()))
    reader.start()
    write_text(fifo, "through the pipe\n")
    reader.join(10)
    assert received == ["through the pipe\n"] and stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_a_device_is_written_in_place_and_never_replaced():
    import stat

    before = os.stat(os.devnull)
    write_text(os.devnull, "nothing\n")
    after = os.stat(os.devnull)
    assert stat.S_ISCHR(after.st_mode) and (before.st_ino, before.st_rdev) == (after.st_ino, after.st_rdev)


def test_a_socket_and_a_symlink_loop_are_refused_in_words(tmp_path):
    import socket

    server = socket.socket(socket.AF_UNIX)
    server.bind(str(tmp_path / "sock"))
    try:
        with pytest.raises(OutputError, match="socket"):
            write_text(tmp_path / "sock", "x")
    finally:
        server.close()
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    with pytest.raises(OutputError, match="loop"):
        write_text(tmp_path / "a", "x")


def test_a_set_follows_a_symlinked_file_into_another_folder(tmp_path):
    folder, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    folder.mkdir()
    elsewhere.mkdir()
    (folder / "d.csv").symlink_to(elsewhere / "d.csv")
    write_set(folder, "d", 1)
    assert (folder / "d.csv").is_symlink() and (elsewhere / "d.csv").read_text().startswith("gen 1")


def test_a_killed_writers_staging_folder_goes_at_the_next_write_of_any_deck(tmp_path):
    from mimic.report.atomic import SET_SUFFIX

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".polynomial.{pid}-abc123{SET_SUFFIX}"
    stale.mkdir()
    (stale / "polynomial.csv").write_bytes(b"x" * 1000)
    live = tmp_path / f".other.{os.getppid()}-def456{SET_SUFFIX}"  # a live process's: kept
    live.mkdir()
    write_set(tmp_path, "cycloidal", 1)
    assert not stale.exists() and live.exists()
