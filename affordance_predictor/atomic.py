"""Outputs that appear whole or not at all: write under a hidden staging folder beside the
target, then rename into place (a rename within one file system is atomic), so a killed
process leaves the old output or nothing, never half a file or half a bag."""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


@contextmanager
def written(path: str | Path) -> Iterator[Path]:
    """``with written(out) as tmp:`` write the file or folder ``tmp`` (it has ``out``'s name, so
    writers that go by the name write the same thing); on success it replaces ``out``, on an
    error it is removed and ``out`` is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{path.name}.partial-", dir=path.parent))
    try:
        tmp = staging / path.name
        yield tmp
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)         # a folder cannot be renamed over another
        os.replace(tmp, path)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
