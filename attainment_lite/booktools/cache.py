"""Which executed chapters ``make book`` may reuse: a key per chapter, digest of everything its run depends on.

Jupyter Book's own cache (jupyter-cache) keys a notebook by its code cells only: a change
in the package, the data or the pins would be served stale. Here a chapter's key is the
SHA-256 of

- the chapter's whole source (its code cells, its parameters, its prose: the glue that
  fills the prose is computed in its cells, so an edit anywhere re-runs it);
- the package's source (every file under ``attainment_lite/`` but caches and bytecode);
- the committed data (every file under ``data/`` but ``data/cache/``), sidecars included;
- the pins (``requirements.txt``, ``pyproject.toml``);
- for a chapter that reads others (``reads_chapters: true``, the scorecard), the keys of
  the chapters before it.

An executed notebook is reused only when the key stored beside it (``<stem>.key``) equals
the key now; a chapter that fails leaves no key, so it is never served. The HTML is
rebuilt only when a chapter ran or the book's own files (``_toc.yml``, ``_config.yml``,
``references.bib``, the package's Sphinx extension and stylesheet) changed.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..atomic import atomic_write_text

__all__ = ["PINS", "BOOK_FILES", "tree_digest", "shared_digest", "chapter_key", "stored_key", "store_key",
           "forget_key", "is_fresh", "html_key"]

#: The pinned environment a run depends on.
PINS = ("requirements.txt", "pyproject.toml")
#: The files the HTML build reads besides the executed chapters.
BOOK_FILES = ("_toc.yml", "_config.yml", "references.bib")
_SKIP_PARTS = {"__pycache__", "cache", ".ipynb_checkpoints"}


def _files(folder: Path):
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.rglob("*")
                  if p.is_file() and not (_SKIP_PARTS & set(p.relative_to(folder).parts)) and p.suffix != ".pyc")


def tree_digest(root: Path, names) -> str:
    """SHA-256 over the files and folders ``names`` under ``root``: each file's path and bytes, in sorted order."""
    root = Path(root)
    h = hashlib.sha256()
    for name in names:
        path = root / name
        files = _files(path) if path.is_dir() else ([path] if path.is_file() else [])
        h.update(f"<{name}:{len(files)}>".encode())
        for f in files:
            h.update(str(f.relative_to(root)).encode() + b"\0")
            h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def shared_digest(root: Path) -> str:
    """What every chapter depends on: the package, the committed data and the pins."""
    return tree_digest(root, ("attainment_lite", "data", *PINS))


def chapter_key(chapter: Path, shared: str, upstream: dict[str, str] | None = None) -> str:
    """The chapter's key: its source, the shared digest and (for a reading chapter) the keys it reads."""
    h = hashlib.sha256()
    h.update(Path(chapter).read_bytes())
    h.update(shared.encode())
    for stem, key in sorted((upstream or {}).items()):
        h.update(f"{stem}={key}".encode())
    return h.hexdigest()


def _key_path(notebook: Path) -> Path:
    return Path(notebook).with_suffix(".key")


def stored_key(notebook: Path) -> str | None:
    """The key stored beside an executed notebook, or None."""
    path = _key_path(notebook)
    return path.read_text().strip() if path.is_file() else None


def store_key(notebook: Path, key: str) -> None:
    """Record that ``notebook`` was executed from inputs of ``key`` (after it succeeded)."""
    atomic_write_text(_key_path(notebook), key + "\n")


def forget_key(notebook: Path) -> None:
    """Before a chapter runs: whatever happens next, its old notebook is no longer trusted."""
    _key_path(notebook).unlink(missing_ok=True)


def is_fresh(notebook: Path, key: str) -> bool:
    """Whether ``notebook`` exists and was executed from inputs of ``key``."""
    return Path(notebook).is_file() and stored_key(notebook) == key


def html_key(root: Path, chapter_keys: dict[str, str]) -> str:
    """The HTML's key: every chapter's key and the book's own files."""
    h = hashlib.sha256(tree_digest(root, BOOK_FILES).encode())
    for stem, key in sorted(chapter_keys.items()):
        h.update(f"{stem}={key}".encode())
    return h.hexdigest()
