"""Output files: checked before any work, written atomically, with the user's permissions.

A file is written to a temporary name beside its destination and renamed into
place, so an interrupted write (Ctrl-C, SIGKILL) never leaves a half file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from bssrdf_api.errors import InputError


def output_file(path, field: str = "--out") -> Path:
    """`path` as a file a command may write: `writable`, in a folder that exists (a typo in a folder
    name must not create a tree of folders)."""
    p = writable(path, field)
    if not p.absolute().parent.is_dir():
        raise InputError(field, f"{p.absolute().parent} does not exist (the folder of {path}); create it first")
    return p


def writable(path, field: str = "--out") -> Path:
    """`path` as a file we may write: not a folder, and no file where its folder should be."""
    p = Path(path)
    if p.is_dir():
        raise InputError(field, f"{path} is a folder; give a file name")
    parent = next((q for q in p.parents if q.exists()), None)
    if parent is not None and not parent.is_dir():
        raise InputError(field, f"{parent} is a file, so {path} cannot be created")
    return p


def atomic_write(path, write, field: str = "--out") -> None:
    """Call ``write(tmp_path)`` and rename the result to `path` (mode 0666 less the umask), making its
    folders (the store's image folders; a command's own output is checked by `output_file` first)."""
    path = writable(path, field)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise InputError(field, f"cannot write {path} ({exc.strerror})") from None
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path, text: str, field: str = "--out") -> None:
    atomic_write(path, lambda tmp: Path(tmp).write_text(text), field)


def current_umask() -> int:
    """The process's umask (reading it means setting it, so it is set back at once)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask
