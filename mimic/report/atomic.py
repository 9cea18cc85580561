"""Write a file completely or not at all, and a run's files as one set.

**One file** (:func:`atomic_open`): the data go to a temporary sibling
``.<name>.<random>.tmp`` (same file system), fsynced, given the usual permissions
(``0666 & ~umask``, as ``open`` would) and renamed onto the target: a reader never sees
half a file, an interrupted write leaves the previous file. Stale temporaries of the same
target (a killed writer's) are removed by the next write.

**A set of files** (:class:`OutputSet`, what ``mimic run --out`` writes: CSV, PNGs, JSON):

1. every file is written into a staging folder ``.<stem>.<pid>-<random>.set.tmp`` beside
   the targets and fsynced; nothing visible has changed yet;
2. the commit record ``.<stem>.commit`` (the staged names, and the previous set's files
   that the new set drops) is written atomically: **the commit point**;
3. the staged files are renamed onto their targets, the dropped ones removed, then the
   commit record and the staging folder.

A kill before step 2 leaves the previous set intact (the staging folder is a stale
temporary); a kill after it leaves a commit record, and :func:`recover` (called by the next
write of the same stem, and by readers before they read a set) finishes the renames: the
new set, complete. ``recover`` also removes stale staging folders and temporaries, and
every new set removes the staging folders of any deck whose writer (the ``<pid>`` in the
name) is dead: a SIGKILL's leftover goes at the next write into the folder.
One writer per stem and folder at a time is assumed (two concurrent runs of one deck into
one folder are not serialised).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import shutil
import stat
import tempfile
from pathlib import Path
from typing import IO, Iterator

from mimic.errors import OutputError

SET_SUFFIX = ".set.tmp"
COMMIT_SUFFIX = ".commit"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_folder(folder: Path) -> None:
    """Make renames in ``folder`` durable (a no-op where folders cannot be opened)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def output_error(path, exc: OSError) -> OutputError:
    """A clear :class:`OutputError` for an ``OSError`` met writing ``path``."""
    reason = exc.strerror or str(exc)
    if exc.errno == errno.EISDIR or (isinstance(exc, IsADirectoryError)):
        reason = "a directory is in the way"
    elif exc.errno == errno.ENOSPC:
        reason = "no space left on the device"
    elif exc.errno == errno.EROFS:
        reason = "the file system is read-only"
    return OutputError(f"cannot write {path}: {reason} (nothing there was changed)")


REGULAR, STREAM = "regular", "stream"


def resolve_target(path: str | os.PathLike) -> tuple[Path, str]:
    """Where a write of ``path`` goes and how: ``(the path, symlinks followed to their
    target, REGULAR)`` for a regular file or a new one (written to a temporary sibling and
    renamed: the atomic replace), ``(path, STREAM)`` for a FIFO or a device (written in
    place: renaming a file onto ``/dev/null`` would replace the device). Anything else is
    refused with an :class:`OutputError`: a directory, a socket, a symlink loop."""
    target = Path(path)
    if target.is_symlink():
        try:
            target = Path(os.path.realpath(target, strict=False))
        except OSError as exc:  # pragma: no cover - realpath(strict=False) raises only on odd systems
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        if target.is_symlink():  # realpath stops at a loop
            raise OutputError(f"cannot write {path}: a loop of symbolic links")
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return target, REGULAR
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    if stat.S_ISREG(mode):
        return target, REGULAR
    if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return target, STREAM
    if stat.S_ISDIR(mode):
        raise OutputError(f"cannot write {path}: a directory is in the way")
    what = "a socket" if stat.S_ISSOCK(mode) else "not a regular file"
    raise OutputError(f"cannot write {path}: it is {what} (mimic writes regular files, FIFOs and devices only)")


def check_target(path: str | os.PathLike) -> Path:
    """``path`` as a Path, or an :class:`OutputError` when a file cannot go there: its
    folder is missing or not a folder, a directory stands where the file would, or it is
    something other than a regular file, a FIFO or a device (:func:`resolve_target`)."""
    target, kind = resolve_target(path)
    if kind == STREAM:
        return Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        reason = f"{parent} is not a folder" if parent.exists() else f"no folder {parent}"
        raise OutputError(f"cannot write {path}: {reason}")
    return Path(path)


def remove_stale_temporaries(target: Path) -> None:
    """Remove ``.<name>.<random>.tmp`` files a killed writer of ``target`` left behind."""
    pattern = re.compile(re.escape(f".{target.name}.") + r"[A-Za-z0-9_]{6,12}\.tmp")
    parent = target.parent if str(target.parent) else Path(".")
    with contextlib.suppress(OSError):
        for entry in os.scandir(parent):
            if pattern.fullmatch(entry.name) and entry.is_file(follow_symlinks=False):
                with contextlib.suppress(OSError):
                    os.unlink(entry.path)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs) -> Iterator[IO]:
    """Open a temporary sibling of ``path`` for writing; on success move it onto ``path``.

    ``mode`` is ``"w"`` (text, UTF-8 unless ``encoding`` is given) or ``"wb"``.
    If the body raises, the temporary file is removed and ``path`` is untouched; an
    ``OSError`` (full disk, read-only file system, a directory in the way) comes out as
    an :class:`~mimic.errors.OutputError` naming the file.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes only, not mode {mode!r}")
    target, kind = resolve_target(path)
    if "b" not in mode:
        kwargs.setdefault("encoding", "utf-8")
        kwargs.setdefault("newline", "")  # callers (csv) choose their own line ends
    if kind == STREAM:
        with _in_place(path, target, mode, kwargs) as handle:
            yield handle
        return
    tmp_name = None
    try:
        if target.is_dir():
            raise IsADirectoryError(errno.EISDIR, "a directory is in the way", str(target))
        remove_stale_temporaries(target)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent or ".")
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp creates 0600 files; give the result the usual permissions.
        os.chmod(tmp_name, 0o666 & ~_umask())
        os.replace(tmp_name, target)
        tmp_name = None
    except OSError as exc:
        raise output_error(target, exc) from None
    finally:
        if tmp_name is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp_name)


@contextlib.contextmanager
def _in_place(shown, target: Path, mode: str, kwargs) -> Iterator[IO]:
    """A FIFO or a device, written in place (no temporary, no rename, no fsync)."""
    try:
        with open(target, mode, **kwargs) as handle:
            yield handle
    except OSError as exc:
        raise output_error(shown, exc) from None


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically."""
    with atomic_open(path, "w") as handle:
        handle.write(text)


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as handle:
        handle.write(data)


def file_digest(path: str | os.PathLike) -> dict:
    """``{"bytes": size, "sha256": hex}`` of a file (the manifest entry of a set's file)."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return {"bytes": size, "sha256": h.hexdigest()}


# --------------------------------------------------------------------------- sets


def _commit_path(folder: Path, stem: str) -> Path:
    return folder / f".{stem}{COMMIT_SUFFIX}"


def recover(folder: str | os.PathLike, stem: str) -> None:
    """Finish or discard an interrupted write of the set ``stem`` in ``folder``.

    A commit record means the new set was complete before the kill: its remaining
    renames are done. Staging folders without one, and stale single-file temporaries of
    the set's files, are removed.
    """
    folder = Path(folder)
    commit = _commit_path(folder, stem)
    kept = None
    try:
        record = json.loads(commit.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        record = None
    if isinstance(record, dict) and isinstance(record.get("staging"), str):
        staging = folder / Path(record["staging"]).name
        try:
            for name in record.get("files", []):
                source = staging / Path(name).name
                if source.exists():
                    _place(source, folder / Path(name).name)
            for name in record.get("dropped", []):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(folder / Path(name).name)
            _fsync_folder(folder)
        except OSError as exc:
            raise output_error(folder / stem, exc) from None
        kept = staging.name
    with contextlib.suppress(FileNotFoundError):
        os.unlink(commit)
    prefix = f".{stem}."
    with contextlib.suppress(OSError):
        for entry in os.scandir(folder):
            if entry.name.startswith(prefix) and entry.name.endswith(SET_SUFFIX) and entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path, ignore_errors=True)
            elif entry.name == kept:
                shutil.rmtree(entry.path, ignore_errors=True)
            elif entry.name.startswith(f".{stem}") and entry.name.endswith(".tmp") and entry.is_file(follow_symlinks=False):
                # a single-file temporary of this set (.polynomial.csv.x8f2k1.tmp, .polynomial_XD1.png.a1b2c3.tmp)
                rest = entry.name[len(stem) + 1:]
                if rest[:1] in (".", "_"):
                    with contextlib.suppress(OSError):
                        os.unlink(entry.path)


def _place(source: Path, destination: Path) -> None:
    """Move a staged file onto ``destination``: renamed onto it (a symlink's target, when it
    is one), copied in place into a FIFO or a device, copied then renamed across file
    systems (a symlink into another one)."""
    target, kind = resolve_target(destination)
    if kind == STREAM:
        with open(source, "rb") as data, open(target, "wb") as out:
            shutil.copyfileobj(data, out)
        os.unlink(source)
        return
    try:
        os.replace(source, target)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        with atomic_open(target, "wb") as out, open(source, "rb") as data:
            shutil.copyfileobj(data, out)
        os.unlink(source)


_STAGING = re.compile(r"\.(?P<stem>.+)\.(?P<pid>\d+)-[A-Za-z0-9_]+" + re.escape(SET_SUFFIX))


def staging_prefix(stem: str) -> str:
    """The name a staging folder of ``stem`` starts with: it holds the writer's process id,
    so that any later write into the folder can tell a killed writer's folder from a live one."""
    return f".{stem}.{os.getpid()}-"


def remove_dead_staging(folder: str | os.PathLike) -> None:
    """Remove the staging folders in ``folder``, of any deck, whose writer is dead (killed
    by SIGKILL before its commit point: a whole set's files, tens of MB): a live writer's
    (another mimic run writing there now) is left alone."""
    with contextlib.suppress(OSError):
        for entry in os.scandir(folder):
            match = _STAGING.fullmatch(entry.name)
            if match and entry.is_dir(follow_symlinks=False) and not _alive(int(match.group("pid"))):
                shutil.rmtree(entry.path, ignore_errors=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # another user's process, or a pid we cannot ask about: keep its folder
    return True


def read_manifest(folder: str | os.PathLike, stem: str) -> dict | None:
    """The set's JSON document (``<stem>.json``) after :func:`recover`, or None."""
    folder = Path(folder)
    recover(folder, stem)
    try:
        return json.loads((folder / f"{stem}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def verify_set(folder: str | os.PathLike, stem: str) -> list[str]:
    """Problems of the set ``stem`` in ``folder``: files the JSON manifest lists that are
    missing or differ from their recorded size and SHA-256 (empty: the set is whole)."""
    document = read_manifest(folder, stem)
    if document is None:
        return [f"no readable {stem}.json"]
    problems = []
    for name, entry in (document.get("manifest") or {}).items():
        path = Path(folder) / name
        if not path.is_file():
            problems.append(f"{name} is missing")
        elif file_digest(path) != entry:
            problems.append(f"{name} is not the file the manifest describes")
    return problems


class OutputSet:
    """The files of one run, written as a set (see the module docstring).

    ::

        with OutputSet(folder, "polynomial") as files:
            csvout.write_csv(files.path("polynomial.csv"), ...)
            jsonout.write_json(files.path("polynomial.json"), ...)

    ``path(name)`` is where to write ``name`` now (inside the staging folder); the set is
    committed when the block ends normally and discarded (previous set intact) if it raises.
    An ``OSError`` comes out as an :class:`~mimic.errors.OutputError`.
    """

    def __init__(self, folder: str | os.PathLike, stem: str):
        self.folder = Path(folder)
        self.stem = stem
        self.names: list[str] = []
        self.staging: Path | None = None
        self.committed = False

    def __enter__(self) -> "OutputSet":
        try:
            self.folder.mkdir(parents=True, exist_ok=True)  # it may have vanished during the run
            recover(self.folder, self.stem)
            remove_dead_staging(self.folder)
            self.staging = Path(tempfile.mkdtemp(prefix=staging_prefix(self.stem), suffix=SET_SUFFIX, dir=self.folder))
        except OSError as exc:
            raise output_error(self.folder / self.stem, exc) from None
        return self

    def path(self, name: str) -> Path:
        """The staged path of the set's file ``name`` (a plain file name)."""
        name = Path(name).name
        try:
            resolve_target(self.folder / name)  # a directory, a socket: refused before anything is written
        except OutputError:
            self.discard()
            raise
        if name not in self.names:
            self.names.append(name)
        return self.staging / name

    def digest(self, name: str) -> dict:
        """The manifest entry of a staged file."""
        return file_digest(self.staging / Path(name).name)

    def discard(self) -> None:
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None

    def __exit__(self, kind, value, tb) -> bool:
        if kind is not None:
            self.discard()
            if isinstance(value, OSError):
                raise output_error(self.folder / self.stem, value) from None
            return False
        try:
            self._commit()
        except BaseException as exc:
            if not self.committed:  # before the commit point: the previous set stands
                self.discard()
            if isinstance(exc, OSError):
                raise output_error(self.folder / (self.names[0] if self.names else self.stem), exc) from None
            raise
        return False

    def _previous_files(self) -> list[str]:
        try:
            document = json.loads((self.folder / f"{self.stem}.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return []
        files = document.get("files") if isinstance(document, dict) else None
        return [Path(f).name for f in files if isinstance(f, str)] if isinstance(files, list) else []

    def _commit(self) -> None:
        staging = self.staging
        umask = _umask()
        for name in self.names:
            os.chmod(staging / name, 0o666 & ~umask)
        for name in self.names:  # a directory (a socket...) put in the way during the run
            try:
                resolve_target(self.folder / name)
            except OutputError:
                self.discard()
                raise
        _fsync_folder(staging)
        dropped = [n for n in self._previous_files() if n not in self.names]
        record = {"staging": staging.name, "files": self.names, "dropped": dropped}
        write_text(_commit_path(self.folder, self.stem), json.dumps(record) + "\n")  # the commit point
        self.committed = True
        _fsync_folder(self.folder)
        recover(self.folder, self.stem)
        self.staging = None
