"""Output paths checked before any work: kind, parent, permission, name length.

Every command that writes validates its output paths first (`out_file`,
`out_dir`), so that a read-only folder or a file where a folder is expected
costs a fraction of a second, not the whole run. The checks:

- the name is not empty and each component fits the file system (NAME_MAX);
- a file path is not a folder, a folder path is not a file;
- an existing file is a regular file: a symbolic link, a FIFO, a device or a
  socket is refused (writing replaces the file by rename, which would silently
  replace the link or the special file, not write through it);
- the folder that will receive the file exists (files) or the nearest existing
  ancestor is a folder (folders, created only when the results are written);
- that folder is writable: probed by creating and removing a temporary file, the
  only test that also sees read-only mounts and dropped privileges.

Folders are not created here: a refused or interrupted run leaves none behind.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from ._io import OutputError

__all__ = ["OutputPathError", "out_file", "out_dir", "name_max"]


class OutputPathError(OutputError):
    """An output path is unusable; the message names the option, the path and why."""


def name_max(folder: Path) -> int:
    """The longest file name the file system of ``folder`` accepts, bytes."""
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _special(mode: int) -> str | None:
    for test, what in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return None


def _nearest_existing(p: Path) -> Path:
    p = p.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_names(option: str, p: Path) -> None:
    base = _nearest_existing(p.parent if p.name else p)
    limit = name_max(base if base.is_dir() else base.parent)
    for part in p.parts:
        if len(os.fsencode(part)) > limit:
            raise OutputPathError(f"{option}: name {part[:24]!r}... is {len(os.fsencode(part))} "
                                  f"bytes; the file system allows {limit}")


def _check_writable(option: str, folder: Path, shown: str) -> None:
    try:
        fd, tmp = tempfile.mkstemp(prefix=".skidder-probe-", dir=folder)
    except OSError as exc:
        raise OutputPathError(f"{option}: cannot write in {shown!r} ({exc.strerror}); "
                              "choose a writable folder") from None
    os.close(fd)
    os.unlink(tmp)


def _check_existing_file(option: str, p: Path) -> None:
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputPathError(f"{option}: {str(p)!r}: {exc.strerror}") from None
    if stat.S_ISLNK(st.st_mode):
        raise OutputPathError(f"{option}: {str(p)!r} is a symbolic link (to "
                              f"{os.readlink(p)!r}); it would be replaced, not written "
                              "through: give the target's path, or remove the link")
    if stat.S_ISDIR(st.st_mode):
        raise OutputPathError(f"{option}: {str(p)!r} is a folder; expected a file name")
    what = _special(st.st_mode)
    if what:
        raise OutputPathError(f"{option}: {str(p)!r} is {what}; expected a regular file "
                              "(it would be replaced)")


def out_file(option: str, path, *, suffixes: tuple[str, ...] | None = None) -> Path:
    """Check an output file path before the work; return it as a `Path`.

    Parameters
    ----------
    option : the command-line option (or field) named in messages, e.g. ``"--out"``
    path : str or Path
    suffixes : accepted suffixes (lower case, with the dot), or None for any

    Raises
    ------
    OutputPathError
    """
    if path is None or str(path).strip() == "":
        raise OutputPathError(f"{option}: empty; expected a file name")
    p = Path(path)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise OutputPathError(f"{option}: {str(p)!r} has suffix {p.suffix or '(none)'!r}; "
                              f"expected {' or '.join(suffixes)}")
    _check_names(option, p)
    _check_existing_file(option, p)
    parent = p.parent
    if not parent.is_dir():
        what = "is a file" if parent.exists() else "does not exist"
        raise OutputPathError(f"{option}: folder {str(parent)!r} {what}; expected an existing "
                              "folder for the file")
    _check_writable(option, parent, str(parent))
    return p


def out_dir(option: str, path, *, files: tuple[str, ...] = ()) -> Path:
    """Check an output folder before the work (it need not exist yet); return it.

    ``files`` are the names the command will write inside it; each is checked
    like `out_file` where it already exists. The folder is not created.

    Raises
    ------
    OutputPathError
    """
    if path is None or str(path).strip() == "":
        raise OutputPathError(f"{option}: empty; expected a folder name")
    p = Path(path)
    _check_names(option, p)
    if p.exists() and not p.is_dir():
        raise OutputPathError(f"{option}: {str(p)!r} is a file; expected a folder (it would "
                              "hold several files)")
    base = _nearest_existing(p)
    if not base.is_dir():
        raise OutputPathError(f"{option}: {str(base)!r} is a file; expected a folder on the "
                              f"way to {str(p)!r}")
    _check_writable(option, base, str(p if p.exists() else base))
    if p.is_dir():
        for name in files:
            _check_existing_file(option, p / name)
    return p
