"""A run directory on disk: atomic writes, a single-writer lock, checkpoint and records.

Layout (every file written whole to a temporary name, fsynced, then renamed, so a run killed at
any moment leaves either the old or the new version of each file, never a torn one)::

    config.json          resolved configuration (pydantic model dump)
    meta.json            what reproduces the run: seed, package versions, physics fingerprint,
                         device, command line
    grammar.bnf          copy of the grammar the run was started with
    checkpoint.json      engine state after the last finished generation + statistics history
    stats.jsonl          one JSON object per finished generation (derived from the checkpoint)
    generations/gen_NNNN.xml   best-of-generation genotype
    lms/gen_NNNN.json    LMS table snapshot (LMS variant)
    best.xml             best-of-run genotype so far
    done                 present once the run met its termination criterion
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import tempfile
from pathlib import Path
from typing import Any


_UMASK = os.umask(0)
os.umask(_UMASK)


class RunDirError(RuntimeError):
    """A run directory that cannot be used: locked, unwritable, or with corrupt files."""


def atomic_write(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file in the same folder, fsync, rename)."""
    path = Path(path)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o666 & ~_UMASK)  # mkstemp's 0600 is not what users expect
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(e, OSError) and e.filename is None:  # fsync's errors name no file
            raise OSError(e.errno, e.strerror, str(path)) from e
        raise


def write_json(path: Path, obj: Any, indent: int | None = 1) -> None:
    """Atomically write ``obj`` as JSON, indented unless ``indent`` is None (the per-generation
    files: Python's C encoder only runs unindented, 2.7x faster on a 390 kB checkpoint)."""
    atomic_write(path, json.dumps(obj, indent=indent, sort_keys=False) + "\n")


def read_json(path: Path) -> Any:
    """Read a JSON file, naming the file in the error if it is corrupt."""
    try:
        return json.loads(Path(path).read_text())
    except json.JSONDecodeError as e:
        raise RunDirError(f"{path}: corrupt JSON at line {e.lineno} column {e.colno}: {e.msg}") from e


class RunDir:
    """One run's folder; holds an exclusive lock (``flock``) while open for writing."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._lock_fd: int | None = None

    # -- locking -----------------------------------------------------------------------------
    def open(self, create: bool = True) -> RunDir:
        """Create (if asked) and lock the folder; refuse an unwritable or locked one up front."""
        try:
            if create:
                self.path.mkdir(parents=True, exist_ok=True)
                (self.path / "generations").mkdir(exist_ok=True)
                (self.path / "lms").mkdir(exist_ok=True)
            elif not self.path.is_dir():
                raise RunDirError(f"{self.path}: no such run directory")
            probe = self.path / ".write-probe"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as e:
            raise RunDirError(f"{self.path}: cannot write here ({e.strerror})") from e
        fd = os.open(self.path / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            os.close(fd)
            if e.errno in (errno.EWOULDBLOCK, errno.EACCES):
                raise RunDirError(f"{self.path}: another process is writing this run") from e
            raise
        self._lock_fd = fd
        # temp files of writes killed half-way; safe to remove, we are the only writer now
        for folder in (self.path, self.path / "generations", self.path / "lms"):
            for stale in folder.glob(".*.tmp"):
                stale.unlink(missing_ok=True)
        return self

    def close(self) -> None:
        """Release the lock."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> RunDir:
        return self if self._lock_fd is not None else self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- records -----------------------------------------------------------------------------
    def file(self, name: str) -> Path:
        """Path of a file inside the run directory."""
        return self.path / name

    @property
    def done(self) -> bool:
        """True once the run has met its termination criterion."""
        return (self.path / "done").exists()

    def load_checkpoint(self) -> dict | None:
        """The last checkpoint ``{"engine": ..., "history": [...]}``, or None before generation 0."""
        p = self.path / "checkpoint.json"
        return read_json(p) if p.exists() else None

    def save_generation(self, checkpoint: dict, best_xml: str, lms: list | None) -> None:
        """Record one finished generation; the checkpoint is written last and is the truth."""
        history = checkpoint["history"]
        gen = history[-1]["generation"]
        atomic_write(self.path / "generations" / f"gen_{gen:04d}.xml", best_xml)
        if lms is not None:
            write_json(self.path / "lms" / f"gen_{gen:04d}.json", lms, indent=None)
        write_json(self.path / "checkpoint.json", checkpoint, indent=None)
        self.write_derived(checkpoint)

    def write_derived(self, checkpoint: dict) -> None:
        """Rewrite files derived from the checkpoint (stats.jsonl, best.xml)."""
        lines = "".join(json.dumps(h) + "\n" for h in checkpoint["history"])
        atomic_write(self.path / "stats.jsonl", lines)
        atomic_write(self.path / "best.xml", checkpoint["best_xml"])

    def mark_done(self) -> None:
        """Mark the run finished."""
        atomic_write(self.path / "done", "")
