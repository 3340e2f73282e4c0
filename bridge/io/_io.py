"""Files written once, whole or not at all: atomic writes, JSON, npz with JSON metadata.

Every writer of skidder goes through `write_atomic` (a temporary file beside the
target, then ``os.replace``): a reader never sees a half-written file, and an
error or an interrupt leaves the previous file, or none. numpy only.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from skidder.analytic import SkidderError, strict_json

__all__ = ["OutputError", "write_atomic", "staged_folder", "json_default", "to_json", "save_npz",
           "load_npz", "save_npz_columns"]


class OutputError(SkidderError):
    """An output path cannot be written; the message names the path."""


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` so that it is either complete or absent.

    The parent folder is created if missing. The file gets mode 0644.
    """
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    with _atomic(path) as f:
        f.write(payload)
    return Path(path)


@contextlib.contextmanager
def _atomic(path: str | Path):
    """A binary file to write ``path`` through: a temporary file beside it (its folder
    made if missing), moved onto it by ``os.replace`` when the block ends, removed if it
    raises; mode 0644."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"{path}: its folder {str(path.parent)!r} is not a directory") from None
    # a short fixed prefix: the temporary name fits wherever the final name does
    fd, tmp = tempfile.mkstemp(prefix=".~", suffix=path.suffix[-8:], dir=path.parent)
    tmp = Path(tmp)
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def json_default(o):
    """``json.dumps(default=...)`` for numpy arrays and scalars."""
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if hasattr(o, "as_dict"):
        return o.as_dict()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def to_json(obj) -> str:
    """Indented standard JSON with numpy scalars and arrays converted.

    Standard JSON has no NaN or infinity: each non-finite float becomes null (say beside
    it why, where it is not obvious; `skidder.analytic.strict_json`). Every JSON file and
    ``--json`` output of skidder goes through here."""
    # through plain JSON first: objects json_default turns into dicts are walked too
    return strict_json(json.loads(json.dumps(obj, default=json_default)), indent=2)


def save_npz(path: str | Path, arrays: Mapping[str, np.ndarray], meta: Mapping) -> Path:
    """Compressed ``.npz`` of ``arrays`` plus ``meta`` as a JSON string under key ``meta``,
    written atomically."""
    if "meta" in arrays:
        raise ValueError("save_npz: 'meta' is reserved for the JSON metadata")
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays, meta=np.array(to_json(dict(meta))))
    return write_atomic(path, buf.getvalue())


def save_npz_columns(path: str | Path, name: str, shape: tuple[int, int], columns,
                     arrays: Mapping[str, np.ndarray], meta: Mapping, *,
                     block: int = 1 << 17) -> Path:
    """`save_npz` of ``arrays``, ``meta`` and one more array ``name`` (ny, nx) float64 that
    is never held whole: ``columns(c0, c1)`` gives its columns c0 .. c1 - 1 (ny, c1 - c0),
    written ``block`` columns at a time in Fortran order (np.load reads it as the same
    array). Compressed, atomic as `write_atomic` (a temporary file beside the target, then
    ``os.replace``)."""
    import zipfile
    if "meta" in arrays or name in arrays or name == "meta":
        raise ValueError(f"save_npz_columns: {name!r} / 'meta' are reserved")
    ny, nx = (int(n) for n in shape)
    with _atomic(path) as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        with zf.open(f"{name}.npy", "w", force_zip64=True) as m:
            np.lib.format.write_array_header_2_0(
                m, {"descr": np.lib.format.dtype_to_descr(np.dtype(float)),
                    "fortran_order": True, "shape": (ny, nx)})
            for c0 in range(0, nx, int(block)):
                z = np.asarray(columns(c0, min(c0 + int(block), nx)), dtype=float)
                m.write(np.ascontiguousarray(z.T).tobytes())
        for k, v in {**arrays, "meta": np.array(to_json(dict(meta)))}.items():
            with zf.open(f"{k}.npy", "w", force_zip64=True) as m:
                np.lib.format.write_array(m, np.asanyarray(v), allow_pickle=False)
    return Path(path)


def load_npz(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """Read a file written by `save_npz`: (arrays, meta). No pickles are loaded.

    Raises KeyError (no meta), ValueError or OSError as numpy does; callers turn
    them into their own error kind naming what the file should have been.
    """
    with np.load(Path(path), allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files if k != "meta"}
        meta = json.loads(str(f["meta"]))
    return arrays, meta


@contextlib.contextmanager
def staged_folder(out_dir: str | Path):
    """Write a set of files together: yield a staging folder inside ``out_dir``; on
    success move every file in (each ``os.replace`` is atomic), on any error or
    interrupt remove the stage (and ``out_dir`` itself if this call created it). The
    folder never holds a half-written set."""
    out = Path(out_dir)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"--out: {str(out)!r} is not a directory") from None
    stage = Path(tempfile.mkdtemp(dir=out, prefix=".staging-"))
    try:
        yield stage
        for f in sorted(stage.iterdir()):
            os.replace(f, out / f.name)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created:             # an interrupted first run leaves no empty folder behind
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
