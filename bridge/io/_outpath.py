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

- an existing file is one skidder wrote there: listed, with the same SHA-256, in
  the folder's manifest (MANIFEST_NAME); any other file of that name, the user's own
  or one changed since, is refused unless ``force`` (the commands' ``--force``).

Folders are not created here: a refused or interrupted run leaves none behind. The
paths checked are claimed; `record_outputs` (the command line calls it when a
command ends) lists the claimed files this run wrote in their folder's manifest,
written atomically.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import tempfile
import threading
import time
from pathlib import Path

from ._io import OutputError, write_atomic

__all__ = ["OutputPathError", "out_file", "out_dir", "name_max", "MANIFEST_NAME",
           "record_outputs", "read_manifest"]

#: The file in an output folder that lists what skidder wrote there, with SHA-256 hashes.
MANIFEST_NAME = ".skidder-manifest.json"
MANIFEST_FORMAT = "skidder-manifest/1"

# (folder, names, time the claim was made) for each checked output path of this process;
# emptied by record_outputs
_claims: list[tuple[Path, tuple[str, ...], int]] = []
_claims_lock = threading.Lock()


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


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_manifest(folder) -> dict:
    """{name: {"sha256", "bytes"}} of the files skidder wrote in ``folder`` ({} if none or
    unreadable: then nothing there counts as skidder's)."""
    try:
        doc = json.loads((Path(folder) / MANIFEST_NAME).read_text(encoding="utf-8"),
                         parse_constant=lambda c: None)
    except (OSError, ValueError):
        return {}
    files = doc.get("files") if isinstance(doc, dict) and doc.get("format") == MANIFEST_FORMAT else None
    return files if isinstance(files, dict) else {}


def _check_owned(option: str, p: Path, force: bool) -> None:
    """Refuse to replace a regular file skidder did not write (or that changed since)."""
    if force or not p.is_file():
        return
    entry = read_manifest(p.parent).get(p.name)
    if isinstance(entry, dict) and entry.get("bytes") == p.stat().st_size \
            and entry.get("sha256") == _sha256(p):
        return
    why = ("changed since skidder wrote it" if isinstance(entry, dict)
           else f"not written by skidder (not in {MANIFEST_NAME})")
    raise OutputPathError(f"{option}: {str(p)!r} exists and was {why}; it would be replaced: "
                          "move it, choose another path, or pass --force to replace it")


def _claim(folder: Path, names: tuple[str, ...]) -> None:
    with _claims_lock:
        _claims.append((folder, names, time.time_ns()))


def record_outputs(*, succeeded: bool = True) -> list[Path]:
    """List in each claimed folder's manifest the claimed files written since their claim
    (sha256, size); forget the claims. Returns the manifests written.

    ``succeeded`` False (the command failed or was interrupted): forget the claims and
    write nothing. A failed command wrote no output (they are written whole at the end),
    and a user's file it refused may be younger than the clock slack below."""
    with _claims_lock:
        claims = list(_claims)
        _claims.clear()
    if not succeeded:
        return []
    by_folder: dict[Path, dict] = {}
    for folder, names, t0 in claims:
        for name in names:
            f = folder / name
            try:
                st = os.stat(f)
            except OSError:
                continue
            if stat.S_ISREG(st.st_mode) and st.st_mtime_ns >= t0 - 2_000_000_000:  # coarse clocks
                by_folder.setdefault(folder, {})[name] = {"sha256": _sha256(f), "bytes": st.st_size}
    written = []
    for folder, new in by_folder.items():
        files = {k: v for k, v in read_manifest(folder).items() if (folder / k).is_file()}
        files.update(new)
        doc = {"format": MANIFEST_FORMAT, "note": "files skidder wrote here; it replaces only "
               "these, unchanged (--force for others)", "files": dict(sorted(files.items()))}
        try:
            written.append(write_atomic(folder / MANIFEST_NAME,
                                        json.dumps(doc, indent=1, allow_nan=False) + "\n"))
        except OSError:
            pass                     # the outputs stand; they will just not count as skidder's
    return written


def out_file(option: str, path, *, suffixes: tuple[str, ...] | None = None,
             force: bool = False) -> Path:
    """Check an output file path before the work; return it as a `Path`.

    Parameters
    ----------
    option : the command-line option (or field) named in messages, e.g. ``"--out"``
    path : str or Path
    suffixes : accepted suffixes (lower case, with the dot), or None for any
    force : replace an existing file that skidder did not write (``--force``)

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
    _check_owned(option, p, force)
    _claim(parent, (p.name,))
    return p


def out_dir(option: str, path, *, files: tuple[str, ...] = (), force: bool = False) -> Path:
    """Check an output folder before the work (it need not exist yet); return it.

    ``files`` are the names the command will write inside it; each is checked
    like `out_file` where it already exists (``force`` as there). The folder is not
    created.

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
            _check_owned(option, p / name, force)
    _claim(p, tuple(files))
    return p
