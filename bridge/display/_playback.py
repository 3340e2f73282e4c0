"""Engine rollout -> viewer: 3-D playback of the recorded body poses, the PSD figure.

The glue between a `skidder.bridge.engine.RolloutResult` and `viz` (which takes arrays
only). Conventions as docs/viewer.md: world x forward, y left, z up, m; a pose
row is ``[x, y, z, qw, qx, qy, qz]``. The solids are the engine model's visual
geoms (`EngineModel.body_shapes`, real dimensions from the Params) plus a few
display-only pieces that make the mechanism readable (`body_parts`). The
scene is shown from its start, t = 0 (flat lead-in, roughness fading in), for at
most MAX_PLAYBACK_S, which bounds playback.html at ~7 MB for any run length.

Outputs of a rollout folder: ``playback.html`` (`write_playback`), ``scene.npz``
(`save_rollout_scene`, read back by `load_rollout_scene` for ``skidder view``)
and ``psd_comparison.png``/``.svg`` (`figures`, cf. the paper's Fig. 9).
"""

from __future__ import annotations

import zipfile
import zlib

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skidder import viz
from skidder.analytic import LazyModule, SkidderError, cut_message

from skidder.analytic import RIDE_CHANNELS
from skidder.bridge.compare import BAND_HZ
from skidder.bridge.io import save_npz, write_atomic

from ._figures import save_figures

transform = LazyModule("scipy.spatial.transform")   # with the display's libraries (viz.load_libraries)

__all__ = ["SceneError", "Part", "RolloutScene", "body_parts", "rollout_scene",
           "write_playback", "save_rollout_scene", "load_rollout_scene", "figures",
           "PLAYBACK_FILE", "SCENE_FILE", "FIGURE_STEM", "MAX_PLAYBACK_S"]

PLAYBACK_FILE = "playback.html"
SCENE_FILE = "scene.npz"
FIGURE_STEM = "psd_comparison"
SCENE_FORMAT = "skidder-rollout-scene/1"
# The animation costs ~3 kB per solid per second of record at 30 fps (meshcat's
# key format); 17 solids x 120 s stays well under the 10 MB a file may take.
MAX_PLAYBACK_S = 120.0
PLAYBACK_AHEAD_M = 5.0   # terrain shown ahead of the foremost body (a repeating grid's)
# Display-only dimensions, m (the Params do not give them).
CAB_HEIGHT_M = 1.5          # cab above its floor plate
BRACKET_M = 0.08            # square section of the bushing brackets
SEAT_SIZE_M = (0.45, 0.45, 0.08)
# The two-track grid is flat across y on each ribbon; for display its edge rows are
# repeated this many cells (dy = T) outward, so the vehicle is not on a narrow strip.
TERRAIN_PAD_CELLS = 2

# Colours by role, so the suspension's relative motion reads at a glance: the
# sprung body (frame, cab, front axle, its hangers) in the machine's yellow, the
# unsprung rear axle and its brackets red, the links between them blue.
COLOURS = {
    "sprung": 0xE0A020, "sprung_axle": 0x8C6A18, "cab": 0xA8CCE8, "seat": 0x303030,
    "axle": 0xC8372D, "link": 0x2F6FE0, "wheel": 0x2A2A2A, "other": 0x909090,
}
CAB_OPACITY = 0.35

# Quaternions (w, x, y, z) of the engine's geom axes (skidder.bridge.engine._visual: the
# geom's local z onto the axis) and of viz's cylinder axis (local y) onto local z.
_C45 = math.sqrt(0.5)
_AXIS_QUAT = {"z": (1.0, 0.0, 0.0, 0.0), "y": (_C45, _C45, 0.0, 0.0), "x": (_C45, 0.0, _C45, 0.0)}
_Y_TO_Z = (_C45, _C45, 0.0, 0.0)


class SceneError(SkidderError):
    """A rollout scene cannot be built or read; the message names the argument or file."""


def _rot(q):
    """scipy Rotation of (w, x, y, z) quaternions, MuJoCo's and meshcat's order."""
    return transform.Rotation.from_quat(np.asarray(q, float), scalar_first=True)


# ------------------------------------------------------------------------ parts
@dataclass(frozen=True)
class Part:
    """One solid rigidly attached to an engine body.

    name : unique, also the key of its poses in the `viz.Playback`
    body : the engine body it rides on
    kind : "box" | "cylinder"; size : viz convention (box full lengths (x, y, z);
        cylinder (radius, length) along the part's local y), m
    pos_m : (3,) part centre in the body frame, m; quat : (4,) part frame in the
        body frame (w, x, y, z)
    color : RGB hex integer; opacity : 0 < opacity <= 1
    """

    name: str
    body: str
    kind: str
    size: tuple
    pos_m: tuple
    quat: tuple
    color: int
    opacity: float = 1.0

    def shape(self):
        return viz.BodyShape(self.name, self.kind, self.size, int(self.color), float(self.opacity))


def _role(body: str, kind: str) -> str:
    if body == "sprung":
        return "sprung_axle" if kind == "cylinder" else "sprung"
    if body == "axle":
        return "axle"
    if body.startswith("link"):
        return "link"
    if body.startswith("tire"):
        return "wheel"
    return "other"


def body_parts(engine_model) -> tuple[Part, ...]:
    """The solids of an engine model in real dimensions, coloured by role.

    From ``engine_model.body_shapes`` (the builder's visual geoms: frame and cab-floor
    boxes, front axle, rear axle, links, wheels of radius R) plus display-only
    pieces derived from the Params: a transparent cab of CAB_HEIGHT_M on the cab
    floor plate, the seat at the ``seat`` site, and (13-DOF) the brackets that
    carry the bushings: sprung-side hangers from the frame down to the link ends
    at (-WB2, ±L1, -h), axle-side brackets from the axle up to (0, ±(L1 + L0), h1).

    Returns
    -------
    tuple of Part, wheels last.
    """
    shapes = getattr(engine_model, "body_shapes", None)
    if not isinstance(shapes, Mapping) or not shapes:
        raise SceneError("engine_model: expected an EngineModel with body_shapes "
                         f"(body -> [(kind, size, pos, axis)]), got {type(engine_model).__name__}")
    parts: list[Part] = []
    for body, items in shapes.items():
        for k, (kind, size, pos, axis) in enumerate(items):
            if kind not in ("box", "cylinder") or axis not in _AXIS_QUAT:
                raise SceneError(f"engine_model.body_shapes[{body!r}][{k}]: unknown kind/axis "
                                 f"{kind!r}/{axis!r}; expected box|cylinder along x|y|z")
            q = np.array(_AXIS_QUAT[axis])
            if kind == "box":
                viz_size = tuple(2.0 * float(s) for s in size)        # half sizes -> lengths
            else:
                viz_size = (float(size[0]), 2.0 * float(size[1]))     # (radius, half length)
                q = (_rot(q) * _rot(_Y_TO_Z)).as_quat(scalar_first=True)
            name = body if len(items) == 1 else f"{body}_{kind}{k}"
            parts.append(Part(name, body, kind, viz_size, tuple(map(float, pos)),
                              tuple(q.tolist()), COLOURS[_role(body, kind)]))
    parts += _display_parts(engine_model, shapes)
    wheel = [p for p in parts if p.body.startswith("tire")]
    return tuple([p for p in parts if p not in wheel] + wheel)


def _display_parts(em, shapes) -> list[Part]:
    p = em.params
    ident = (1.0, 0.0, 0.0, 0.0)
    out = []
    boxes = [(size, pos) for kind, size, pos, _ in shapes.get("sprung", []) if kind == "box"]
    if len(boxes) >= 2:
        # the cab-floor plate is the highest sprung box; the cab stands on it
        (hx, hy, hz), (x, y, z) = max(boxes, key=lambda b: b[1][2])
        out.append(Part("cab", "sprung", "box", (2 * hx, 2 * hy, CAB_HEIGHT_M),
                        (x, y, z + hz + CAB_HEIGHT_M / 2), ident, COLOURS["cab"], CAB_OPACITY))
    try:
        seat = em.model.site("seat").pos
    except (AttributeError, KeyError):
        seat = None
    if seat is not None:
        sx, sy, sz = SEAT_SIZE_M
        out.append(Part("seat", "sprung", "box", SEAT_SIZE_M,
                        (float(seat[0]), float(seat[1]), float(seat[2]) - sz / 2), ident,
                        COLOURS["seat"]))
    if "axle" in shapes and "link_right" in shapes:
        b = BRACKET_M
        for side, s in (("right", -1.0), ("left", 1.0)):
            out.append(Part(f"hanger_{side}", "sprung", "box", (b, b, p.h),
                            (-p.WB2, s * p.L1, -p.h / 2), ident, COLOURS["sprung"]))
            out.append(Part(f"bracket_{side}", "axle", "box", (b, b, p.h1),
                            (0.0, s * (p.L1 + p.L0), p.h1 / 2), ident, COLOURS["axle"]))
    return out


# ----------------------------------------------------------------------- scene
@dataclass(frozen=True, eq=False)
class RolloutScene:
    """What the viewer needs of a rollout: body poses, the solids, the terrain.

    times_s : (n_f,) pose sample times, s (from the run's t = 0)
    body_names : (n_b,) engine bodies that carry a part
    body_pos : (n_f, n_b, 3) body origins in the world, m (float32: display only,
        54 µm at 450 m)
    body_quat : (n_f, n_b, 4) body orientations (w, x, y, z)
    parts : the solids (`body_parts`)
    terrain : (x_m (nx,), y_m (ny,), z_m (ny, nx)) the heightfield as MuJoCo holds
        it, edge rows repeated TERRAIN_PAD_CELLS cells outward, m
    title : shown on screen
    meta : vehicle, tires, speed_mps, analysis_start_s, label, heightfield meta
    """

    times_s: np.ndarray
    body_names: tuple
    body_pos: np.ndarray
    body_quat: np.ndarray
    parts: tuple
    terrain: tuple
    title: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        t = np.asarray(self.times_s, float)
        nb = len(self.body_names)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
            raise SceneError(f"times_s: expected >= 2 increasing times (s), got shape {t.shape}")
        for name, arr, d in (("body_pos", self.body_pos, 3), ("body_quat", self.body_quat, 4)):
            if np.shape(arr) != (t.size, nb, d):
                raise SceneError(f"{name}: expected shape ({t.size}, {nb}, {d}), got {np.shape(arr)}")
        for name, arr in (("body_pos", self.body_pos), ("body_quat", self.body_quat)):
            if not np.issubdtype(np.asarray(arr).dtype, np.number) or not np.isfinite(arr).all():
                raise SceneError(f"{name}: expected finite numbers")
        # a zero quaternion is no orientation (it cannot be normalised)
        if np.any(np.linalg.norm(np.asarray(self.body_quat, float), axis=-1) < 1e-6):
            raise SceneError("body_quat: a zero quaternion; expected unit quaternions (w, x, y, z)")
        for p in self.parts:
            if not (np.all(np.isfinite(p.quat)) and np.linalg.norm(p.quat) > 1e-6):
                raise SceneError(f"parts: {p.name!r} quaternion {p.quat!r}; expected a unit quaternion")
        missing = sorted({p.body for p in self.parts} - set(self.body_names))
        if missing:
            raise SceneError(f"parts: bodies {missing} have no poses (body_names {list(self.body_names)})")

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] - self.times_s[0])

    def part_poses(self, *, max_duration_s: float | None = MAX_PLAYBACK_S):
        """(times_s (n,), {part name: (n, 7) world pose}) of the first max_duration_s."""
        t = np.asarray(self.times_s, float)
        n = t.size
        if max_duration_s is not None:
            if not (math.isfinite(max_duration_s) and max_duration_s > 0):
                raise SceneError(f"max_duration_s: {max_duration_s!r} must be finite and > 0 s")
            n = max(2, int(np.searchsorted(t, t[0] + max_duration_s + 1e-9, side="right")))
        pos = np.asarray(self.body_pos[:n], float)
        quat = np.asarray(self.body_quat[:n], float)
        quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
        index = {b: i for i, b in enumerate(self.body_names)}
        poses = {}
        for part in self.parts:
            i = index[part.body]
            rb = _rot(quat[:, i])
            p = pos[:, i] + rb.apply(np.asarray(part.pos_m))
            poses[part.name] = np.column_stack([p, (rb * _rot(part.quat)).as_quat(scalar_first=True)])
        return t[:n], poses

    def playback(self, *, exaggeration: float = 1.0, max_duration_s: float | None = MAX_PLAYBACK_S):
        """The `viz.Playback` of the first ``max_duration_s`` seconds (None: all).

        exaggeration : factor on the vertical motion and the terrain relief (viz's
            ``vertical_exaggeration``; stated on screen)
        """
        k = float(exaggeration)
        if not (math.isfinite(k) and k > 0):
            raise SceneError(f"exaggeration: {exaggeration!r} must be finite and > 0")
        t, poses = self.part_poses(max_duration_s=max_duration_s)
        title = self.title
        if t[-1] < self.times_s[-1] - 1e-9:
            title += f" \u2014 first {t[-1] - t[0]:.0f} s of {self.duration_s:.0f} s"
        return viz.Playback(times_s=t, poses=poses, shapes=[p.shape() for p in self.parts],
                            terrain=self.terrain, vertical_exaggeration=k, title=title)


def _display_terrain(hf, x_reach_m: float | None = None) -> tuple:
    if hf.source is not None:     # a windowed terrain: the columns the record reaches
        hf = hf.view(hf.x0_m, hf.x_end_m if x_reach_m is None else min(x_reach_m, hf.x_end_m))
    z = np.asarray(hf.quantised(), float)
    x = np.asarray(hf.x_m, float)
    if hf.wrap is not None and x_reach_m is not None and x_reach_m > hf.x_end_m:
        # a repeating terrain (Heightfield.wrap) under a record that outruns its grid:
        # laid out as far as the record goes, its columns read whole periods back
        x = hf.x0_m + hf.dx_m * np.arange(int(np.ceil((x_reach_m - hf.x0_m) / hf.dx_m)) + 1)
        z = z[:, np.rint((hf.wrap_x(x) - hf.x0_m) / hf.dx_m).astype(int)]
    y = np.asarray(hf.y_m, float)
    n = TERRAIN_PAD_CELLS
    if n:
        z = np.concatenate([np.repeat(z[:1], n, axis=0), z, np.repeat(z[-1:], n, axis=0)])
        y = np.concatenate([y[0] - hf.dy_m * np.arange(n, 0, -1), y,
                            y[-1] + hf.dy_m * np.arange(1, n + 1)])
    return x, y, z


def _title(result, engine_model) -> str:
    hm = (result.meta or {}).get("hfield", {})
    p = getattr(engine_model, "params", None)
    bits = [f"{result.vehicle} {getattr(p, 'name', '') or 'custom'}".strip(),
            f"{result.tires} tires", f"{result.speed_mps * 3.6:.3g} km/h"]
    if hm.get("terrain"):
        bits.append(f"terrain {hm['terrain']}, seed {hm.get('seed', '?')}")
    bits.append(f"analysis from t = {result.analysis_start_s:.1f} s")
    return ", ".join(bits)


def rollout_scene(result, engine_model, heightfield, *, title: str | None = None) -> RolloutScene:
    """The `RolloutScene` of one rollout.

    Parameters
    ----------
    result : skidder.bridge.engine.RolloutResult (pose_time_s, body_names, body_pos, body_quat)
    engine_model : the skidder.bridge.engine.EngineModel the run used (its body_shapes, Params)
    heightfield : the skidder.bridge.terrain.Heightfield it ran over
    title : default: vehicle, parameters, tires, speed, terrain, seed
    """
    for name in ("pose_time_s", "body_names", "body_pos", "body_quat"):
        if not hasattr(result, name):
            raise SceneError(f"result: expected a RolloutResult with {name}, got {type(result).__name__}")
    parts = body_parts(engine_model)
    names = list(result.body_names)
    used = [b for b in names if any(p.body == b for p in parts)]
    missing = sorted({p.body for p in parts} - set(names))
    if missing:
        raise SceneError(f"result: no poses of bodies {missing} (recorded: {names}); "
                         "was it rolled out with this engine model?")
    idx = [names.index(b) for b in used]
    bx = np.asarray(result.body_pos)[..., 0]
    reach = float(bx.max()) + PLAYBACK_AHEAD_M if bx.size else None
    meta = {"vehicle": result.vehicle, "tires": result.tires, "speed_mps": float(result.speed_mps),
            "analysis_start_s": float(result.analysis_start_s), "label": result.label,
            "params": getattr(engine_model.params, "name", ""),
            "hfield": (result.meta or {}).get("hfield", dict(getattr(heightfield, "meta", {})))}
    return RolloutScene(times_s=np.asarray(result.pose_time_s, float), body_names=tuple(used),
                        body_pos=np.asarray(result.body_pos)[:, idx].astype(np.float32),
                        body_quat=np.asarray(result.body_quat)[:, idx].astype(np.float32),
                        parts=parts,
                        terrain=_display_terrain(heightfield, reach),
                        title=_title(result, engine_model) if title is None else str(title),
                        meta=meta)


def _scene_of(result, engine_model, heightfield, title) -> RolloutScene:
    if isinstance(result, RolloutScene):
        return result if title is None else dataclasses.replace(result, title=str(title))
    return rollout_scene(result, engine_model, heightfield, title=title)


def write_playback(result, engine_model, heightfield, out_dir, *, exaggeration: float = 1.0,
                   max_duration_s: float | None = MAX_PLAYBACK_S, fps: float = 30.0,
                   title: str | None = None) -> Path:
    """Write ``out_dir/playback.html``: the rollout as one offline, looping 3-D page.

    Parameters
    ----------
    result, engine_model, heightfield : see `rollout_scene`
    out_dir : folder (created if missing)
    exaggeration : factor on vertical motion and terrain relief, stated on screen
    max_duration_s : show the first this many seconds of the run (None: all); the
        default keeps the file under 10 MB (docs/viewer.md)
    fps : animation frame rate, frames/s

    A `RolloutScene` may be passed as ``result`` with ``engine_model`` and
    ``heightfield`` None (a caller that writes scene.npz too builds it once).

    Returns
    -------
    pathlib.Path of the file.
    """
    scene = _scene_of(result, engine_model, heightfield, title)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pb = scene.playback(exaggeration=exaggeration, max_duration_s=max_duration_s)
    return write_atomic(out / PLAYBACK_FILE, viz.playback_html(pb, fps=fps))


# ------------------------------------------------------------------- scene.npz
def save_rollout_scene(result, engine_model, heightfield, out_dir, *,
                       title: str | None = None) -> Path:
    """Write ``out_dir/scene.npz`` (atomically): what ``skidder view`` shows.

    The whole run's body poses (float32), the parts, the display terrain, title
    and meta; `load_rollout_scene` reads it back. A `RolloutScene` may be passed
    as ``result`` with ``engine_model`` and ``heightfield`` None.
    """
    scene = _scene_of(result, engine_model, heightfield, title)
    x, y, z = scene.terrain
    parts = scene.parts
    size = np.full((len(parts), 3), np.nan)
    for i, p in enumerate(parts):
        size[i, :len(p.size)] = p.size
    arrays = dict(
        format=np.array(SCENE_FORMAT), times_s=np.asarray(scene.times_s, float),
        body_names=np.array(scene.body_names, dtype=str),
        body_pos=np.asarray(scene.body_pos, np.float32), body_quat=np.asarray(scene.body_quat, np.float32),
        part_name=np.array([p.name for p in parts], dtype=str),
        part_body=np.array([p.body for p in parts], dtype=str),
        part_kind=np.array([p.kind for p in parts], dtype=str), part_size=size,
        part_pos_m=np.array([p.pos_m for p in parts], float),
        part_quat=np.array([p.quat for p in parts], float),
        part_color=np.array([p.color for p in parts], np.int64),
        part_opacity=np.array([p.opacity for p in parts], float),
        terrain_x_m=np.asarray(x, float), terrain_y_m=np.asarray(y, float),
        terrain_z_m=np.asarray(z, float), title=np.array(scene.title))
    return save_npz(Path(out_dir) / SCENE_FILE, arrays, scene.meta)




def load_rollout_scene(out_dir) -> RolloutScene:
    """Read ``out_dir/scene.npz`` written by `save_rollout_scene`.

    Raises
    ------
    SceneError
        The folder does not exist, holds no scene.npz, or the file is not a
        rollout scene of this format.
    """
    d = Path(out_dir)
    if not d.is_dir():
        raise SceneError(f"DIR: {str(d)!r} is not a directory (expected a `skidder rollout --out` folder)")
    path = d / SCENE_FILE
    if not path.is_file():
        raise SceneError(f"DIR: {str(d)!r} holds no rollout scene ({SCENE_FILE}); "
                         "write one with `skidder rollout --out DIR`")
    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic != b"PK\x03\x04":           # np.load would try other formats and say odd things
        raise SceneError(f"{path}: not a skidder rollout scene (not a zip archive, as a .npz is: "
                         f"{'empty' if not magic else 'starts with ' + repr(magic)}); write one with "
                         "`skidder rollout --out DIR`")
    try:
        # our own handle: np.load leaves its file open when the archive is broken
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as f:
            fmt = str(f["format"])
            if fmt != SCENE_FORMAT:
                raise SceneError(f"{path}: format {fmt!r}, expected {SCENE_FORMAT!r}")
            parts = []
            for i, name in enumerate(f["part_name"]):
                kind = str(f["part_kind"][i])
                n = 3 if kind == "box" else 2
                parts.append(Part(str(name), str(f["part_body"][i]), kind,
                                  tuple(float(v) for v in f["part_size"][i, :n]),
                                  tuple(float(v) for v in f["part_pos_m"][i]),
                                  tuple(float(v) for v in f["part_quat"][i]),
                                  int(f["part_color"][i]), float(f["part_opacity"][i])))
            return RolloutScene(
                times_s=f["times_s"], body_names=tuple(str(b) for b in f["body_names"]),
                body_pos=f["body_pos"], body_quat=f["body_quat"], parts=tuple(parts),
                terrain=(f["terrain_x_m"], f["terrain_y_m"], f["terrain_z_m"]),
                title=str(f["title"]), meta=json.loads(str(f["meta"])))
    except SkidderError as exc:          # the scene's own checks name the array, not the file
        if str(exc).startswith(str(path)):
            raise
        raise SceneError(f"{path}: not a skidder rollout scene ({cut_message(exc, 200)})") from None
    except (KeyError, ValueError, OSError, IndexError, TypeError, EOFError, zlib.error,
            zipfile.BadZipFile, NotImplementedError) as exc:
        raise SceneError(f"{path}: not a skidder rollout scene ({type(exc).__name__}: "
                         f"{cut_message(exc, 200)})") from None


# --------------------------------------------------------------------- figures
_CHANNEL_LABELS = {"z": "seat z", "theta": "pitch \u03b8", "phi": "roll \u03c6"}
_UNITS = {"z": "m/s²", "theta": "rad/s²", "phi": "rad/s²"}


def figures(comparison, out_dir, *, band_hz=None) -> list[Path]:
    """Engine vs analytic acceleration PSDs with the 95 % band (cf. the paper's Fig. 9).

    One panel per channel (seat z, m/s²; pitch θ and roll φ, rad/s²), log-log over
    the comparison band, written as ``out_dir/psd_comparison.png`` and ``.svg``.

    Parameters
    ----------
    comparison : skidder.bridge.compare.Comparison, or mapping tire mode -> Comparison;
        with both "bonded" and "contact", the contact run is the dashed curve
    out_dir : folder (created if missing)
    band_hz : (lo, hi) frequency range shown, Hz (default skidder.bridge.compare.BAND_HZ)

    Returns
    -------
    [png path, svg path]
    """
    comps = dict(comparison) if isinstance(comparison, Mapping) else {comparison.tires: comparison}
    if not comps:
        raise SceneError("comparison: empty mapping; expected tire mode -> Comparison")
    main = comps.get("bonded") or next(iter(comps.values()))
    contact = comps.get("contact") if "bonded" in comps else None
    lo, hi = BAND_HZ if band_hz is None else band_hz
    f = main.channels[next(iter(RIDE_CHANNELS))].freq_hz
    sel = (f >= lo - 1e-9) & (f <= hi + 1e-9)
    if sel.sum() < 2:
        raise SceneError(f"band_hz: {band_hz!r} holds fewer than 2 Welch bins")

    def by_channel(comp, attr):
        return {_CHANNEL_LABELS[c]: np.asarray(getattr(comp.channels[c], attr))[sel] for c in RIDE_CHANNELS}

    # the window the Welch estimate (and so nu) covers: the whole analysed run, not the record
    title = (f"Engine vs analytic PSDs: {main.vehicle}, {main.speed_mps * 3.6:.3g} km/h, "
             f"{main.analysed_s:.0f} s analysed, \u03bd = {main.nu:.0f}")
    labels = {"engine": f"engine (MuJoCo), {main.tires} tires"}
    if contact is not None:
        labels["contact"] = "engine, one-sided contact"
    units = {_CHANNEL_LABELS[c]: _UNITS[c] for c in RIDE_CHANNELS}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    png, svg = out / f"{FIGURE_STEM}.png", out / f"{FIGURE_STEM}.svg"
    fig = viz.plot_psd_comparison(
        f[sel], by_channel(main, "psd_analytic"), by_channel(main, "psd_engine"),
        by_channel(main, "band_lo"), by_channel(main, "band_hi"), unit=units,
        psd_contact=None if contact is None else by_channel(contact, "psd_engine"),
        title=title, labels=labels)
    return save_figures(fig, [png, svg])
