"""Samples read from a dataset folder, kept in it (``FOLDER/cache/``) for the next training
that reads the same: the placeability and graspability arrays (``affordance.dataset``) and the
path model's windows (``motion.path``). A file is named by what its samples depend on, the
folder's sessions (name, size and time of change of every ``pN_K_*.hdf5``: a session written
again makes another name) and what the caller adds; it is written whole or not at all."""

from __future__ import annotations

import hashlib
import json
import logging
import zipfile
from pathlib import Path

import numpy as np

from ..atomic import written

CACHE_FOLDER = "cache"

_log = logging.getLogger(__name__)


def cache_file(folder: str | Path, name: str, *parts) -> Path:
    """``FOLDER/cache/NAME_KEY.npz``, KEY the hash of the folder's session files and ``parts``
    (anything ``json`` writes: versions, settings, the digest of a model the samples read)."""
    folder = Path(folder)
    files = sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in folder.glob("p*_*_*.hdf5"))
    key = hashlib.sha1(json.dumps([files, *parts]).encode()).hexdigest()[:12]
    return folder / CACHE_FOLDER / f"{name}_{key}.npz"


def read_cache(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays of the cache file ``path``; None where there is none, or where it cannot be
    read (with a warning: the caller reads the sessions and writes it again)."""
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        _log.warning("cache %s unreadable (%s): reading the sessions", path, exc)
        return None


def write_cache(path: Path, arrays: dict[str, np.ndarray]) -> bool:
    """``arrays`` into the cache file ``path``, whole or not at all (``atomic.written``). A folder
    that cannot be written to keeps nothing (a warning; the next training reads the sessions
    again): False."""
    try:
        with written(path) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **arrays)
    except OSError as exc:
        _log.warning("cannot keep the samples in %s (%s): the next training reads the sessions again", path, exc)
        return False
    return True


def file_digest(path: str | Path) -> str:
    """The SHA-1 of a file's bytes (a checkpoint's, for a key of ``cache_file``)."""
    return hashlib.sha1(Path(path).read_bytes()).hexdigest()
