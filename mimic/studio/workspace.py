"""The folder the studio was opened on, and the example decks: where the page may read and write.

Every path the page sends is a relative name inside the folder; it is resolved (symbolic
links followed) and refused unless it stays inside, names a deck (``.deck``, ``.csmp``) and
is within the deck-size limit. The examples (the thesis decks, ``decks/examples/``,
``decks/csmp/`` of mimic's source folder) are read-only. Writes are atomic
(``mimic.report.atomic``): a crash never leaves half a deck.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

DECK_SUFFIXES = (".deck", ".csmp")
#: Folders never listed (version control, environments, caches).
SKIPPED_FOLDERS = {".git", ".venv", "venv", "node_modules", "__pycache__", ".tox", ".mypy_cache", ".pytest_cache"}
MAX_LISTED = 400  # decks listed from the folder at most (a classroom folder holds tens)
MAX_DEPTH = 3  # folder levels searched below the root

#: The example groups as the page shows them: (key, title, sub-folder of decks/, recursive).
EXAMPLE_GROUPS = (
    ("thesis", "Thesis decks (Gunzelmann 1982, Koster 1973)", "", False),
    ("examples", "decks/examples (teaching)", "examples", True),
    ("csmp", "decks/csmp (IBM CSMP III)", "csmp", False),
)


class WorkspaceError(Exception):
    """A path the page may not use; ``status`` is the HTTP status that says why."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


def examples_root() -> Path | None:
    """mimic's ``decks/`` folder beside the package (an editable or source install), or None."""
    root = Path(__file__).resolve().parents[2] / "decks"
    return root if (root / "polynomial.deck").is_file() else None


@dataclass(frozen=True)
class Workspace:
    """The folder ``root`` (resolved) and the largest deck it reads or writes (bytes)."""

    root: Path
    max_deck_bytes: int

    @classmethod
    def open(cls, folder: str | os.PathLike, max_deck_bytes: int) -> "Workspace":
        return cls(Path(folder).resolve(), max_deck_bytes)

    # ------------------------------------------------------------------ paths
    def resolve(self, name: str, root: Path | None = None) -> Path:
        """The file ``name`` (relative, '/'-separated) inside ``root`` (the folder), or a
        WorkspaceError: absolute names, '..', a link leading out, a name not a deck."""
        base = root or self.root
        if not isinstance(name, str) or not name.strip():
            raise WorkspaceError(400, "a deck name is needed (such as lesson1.deck)")
        if "\\" in name or "\x00" in name:
            raise WorkspaceError(400, f"{name!r}: use '/' between folders and no special characters")
        pure = PurePosixPath(name)
        if pure.is_absolute() or ".." in pure.parts:
            raise WorkspaceError(403, f"{name}: only files inside {self.root} can be opened or saved")
        if pure.suffix.lower() not in DECK_SUFFIXES:
            raise WorkspaceError(400, f"{name}: a deck's name ends in {' or '.join(DECK_SUFFIXES)}")
        target = (base / pure).resolve()
        if not target.is_relative_to(base):
            raise WorkspaceError(403, f"{name}: it leads outside {base} (a link?)")
        return target

    def relative(self, path: Path, root: Path | None = None) -> str:
        return path.relative_to(root or self.root).as_posix()

    # ------------------------------------------------------------------ listing
    def decks(self) -> list[str]:
        """The decks in the folder and a few levels below, as relative names, sorted."""
        return list_decks(self.root, recursive=True)

    def examples(self) -> list[dict]:
        """The example groups: ``{"key", "title", "decks": [names]}`` (empty without mimic's decks/)."""
        root = examples_root()
        if root is None:
            return []
        groups = []
        for key, title, sub, recursive in EXAMPLE_GROUPS:
            folder = root / sub
            names = list_decks(folder, recursive=recursive) if folder.is_dir() else []
            groups.append({"key": key, "title": title, "decks": [f"{sub}/{n}" if sub else n for n in names]})
        return groups

    # ------------------------------------------------------------------ reading and writing
    def read(self, name: str, example: bool = False) -> dict:
        """``{"name", "text", "example"}`` of a deck of the folder (or of the examples)."""
        root = examples_root() if example else self.root
        if root is None:
            raise WorkspaceError(404, "the example decks are not installed (they come with mimic's source folder)")
        path = self.resolve(name, root)
        if not path.is_file():
            raise WorkspaceError(404, f"no deck {name} in {root}")
        size = path.stat().st_size
        if size > self.max_deck_bytes:
            raise WorkspaceError(413, f"{name} is {size:,} bytes, over the studio's deck limit of {self.max_deck_bytes:,}")
        text = path.read_text(encoding="utf-8", errors="replace")
        return {"name": PurePosixPath(name).name if example else self.relative(path, root), "text": text, "example": example}

    def save(self, name: str, text: str, overwrite: bool = False) -> dict:
        """Write ``text`` to the deck ``name`` in the folder; an existing deck only with ``overwrite``."""
        from mimic.errors import OutputError
        from mimic.report.atomic import write_text

        if not isinstance(text, str):
            raise WorkspaceError(400, "the deck text must be a string")
        size = len(text.encode("utf-8"))
        if size > self.max_deck_bytes:
            raise WorkspaceError(413, f"the deck is {size:,} bytes, over the studio's deck limit of {self.max_deck_bytes:,}")
        path = self.resolve(name)
        if not path.parent.is_dir():
            raise WorkspaceError(404, f"{name}: there is no folder {self.relative(path.parent)} in {self.root}")
        if path.exists() and not overwrite:
            raise WorkspaceError(409, f"{name} exists; save again to replace it")
        try:
            write_text(path, text)
        except OutputError as exc:
            raise WorkspaceError(507, str(exc)) from None
        return {"name": self.relative(path), "bytes": size}


def list_decks(root: Path, recursive: bool) -> list[str]:
    """Deck files under ``root`` (hidden and environment folders skipped), relative, sorted."""
    found: list[str] = []
    root = root.resolve()
    for folder, subfolders, files in os.walk(root):
        here = Path(folder)
        depth = len(here.relative_to(root).parts)
        subfolders[:] = sorted(s for s in subfolders
                               if recursive and depth < MAX_DEPTH and not s.startswith(".") and s not in SKIPPED_FOLDERS)
        for f in sorted(files):
            if f.lower().endswith(DECK_SUFFIXES) and not f.startswith("."):
                path = here / f
                if path.resolve().is_relative_to(root):  # a link leading out is not listed
                    found.append(path.relative_to(root).as_posix())
                if len(found) >= MAX_LISTED:
                    return sorted(found)
    return sorted(found)
