"""A 3-D playback from plain arrays: terrain mesh, body solids, animation, HTML.

The scene is made of meshcat 0.3.2 commands built in this process (no meshcat
server): ``set_object`` for the terrain (a trimesh triangle mesh) and one solid
per body, ``set_transform`` for the first frame and ``set_animation`` for the
resampled poses. `playback_html` inlines meshcat's viewer script and these
commands into one HTML file that plays offline; `viz.LiveViewer` sends the same
commands over a websocket. See ``docs/viewer.md``.
"""

from __future__ import annotations

import base64
import html
import json
import math
import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import msgpack
import numpy as np
from skidder.analytic import LazyModule

from ._util import VizError, as_array

# loaded at the first scene (or ahead, by load_libraries), not with viz
transform = LazyModule("scipy.spatial.transform")

__all__ = [
    "BodyShape",
    "Playback",
    "terrain_mesh",
    "resample_poses",
    "exaggerate_poses",
    "playback_html",
    "load_libraries",
]

_KINDS = {"box": 3, "cylinder": 2, "sphere": 1}
_ROOT = "/meshcat/skidder"
# Terrain meshes above this many vertices are block-averaged down (about
# 20 bytes per vertex in the file once colours and faces are counted).
_MAX_TERRAIN_VERTICES = 20_000


@dataclass(frozen=True)
class BodyShape:
    """The solid drawn for one body, in the body's own frame (centred on it).

    Parameters
    ----------
    name : str
        Body name; the key of its poses in `Playback.poses`.
    kind : {"box", "cylinder", "sphere"}
    size : tuple of float
        box: full lengths ``(x, y, z)`` in m; cylinder: ``(radius, length)`` in m,
        the axis along the body's local y (a wheel's axle); sphere: ``(radius,)`` m.
    color : int
        RGB as a hex integer, e.g. ``0xD0A020``.
    opacity : float
        1.0 opaque; below 1 drawn transparent.
    """

    name: str
    kind: str
    size: tuple
    color: int
    opacity: float = 1.0

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise VizError(f"BodyShape.name: expected a non-empty string without '/', got {self.name!r}")
        if self.kind not in _KINDS:
            raise VizError(f"BodyShape.kind: expected one of {sorted(_KINDS)}, got {self.kind!r}")
        size = tuple(np.atleast_1d(np.asarray(self.size, dtype=float)).tolist())
        if len(size) != _KINDS[self.kind] or not all(math.isfinite(s) and s > 0 for s in size):
            raise VizError(f"BodyShape.size: a {self.kind} needs {_KINDS[self.kind]} positive lengths (m), "
                           f"got {self.size!r}")
        object.__setattr__(self, "size", size)
        if not isinstance(self.color, (int, np.integer)) or not 0 <= int(self.color) <= 0xFFFFFF:
            raise VizError(f"BodyShape.color: expected an RGB hex integer 0x000000..0xFFFFFF, got {self.color!r}")
        if not 0 < float(self.opacity) <= 1:
            raise VizError(f"BodyShape.opacity: expected 0 < opacity <= 1, got {self.opacity!r}")

    @property
    def half_extent_m(self) -> float:
        """Radius of a sphere that holds the solid, in m."""
        if self.kind == "box":
            return 0.5 * math.hypot(*self.size)
        if self.kind == "cylinder":
            return math.hypot(self.size[0], 0.5 * self.size[1])
        return self.size[0]


@dataclass(frozen=True, eq=False)
class Playback:
    """A recorded motion to show: body poses over time and the terrain.

    Parameters
    ----------
    times_s : (n_time,) array
        Sample times in s, strictly increasing (need not be uniform).
    poses : dict str -> (n_time, 7) array
        Per body, ``[x, y, z, qw, qx, qy, qz]`` in the world frame (m; unit
        quaternion in MuJoCo's order, scalar first). z is up.
    shapes : list of BodyShape
        One per body in ``poses``.
    terrain : tuple ``(x_m (nx,), y_m (ny,), z_m (ny, nx))`` or None
        Heightfield on a grid, m; ``z_m[j, i]`` is the height at ``(x_m[i], y_m[j])``.
    vertical_exaggeration : float
        Factor on the vertical motion of each body about its mean pose (and on
        the roll/pitch about the mean attitude) and on the terrain relief about
        the mean ground height under the bodies. Stated on screen when not 1.
    title : str
        Shown on screen and as the HTML title.
    """

    times_s: np.ndarray
    poses: dict
    shapes: list
    terrain: tuple | None = None
    vertical_exaggeration: float = 1.0
    title: str = ""
    _names: tuple = field(init=False, repr=False)

    def __post_init__(self):
        t = as_array("times_s", self.times_s, ndim=1)
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise VizError(f"times_s: expected at least 2 strictly increasing times (s), got {t.size} samples"
                           + ("" if t.size < 2 else f" with min step {np.min(np.diff(t)):.3g} s"))
        if not isinstance(self.poses, dict) or not self.poses:
            raise VizError(f"poses: expected a non-empty dict name -> (n_time, 7) array, got {type(self.poses).__name__}")
        poses = {}
        for name, p in self.poses.items():
            arr = as_array(f"poses[{name!r}]", p, shape=(t.size, 7))
            qn = np.linalg.norm(arr[:, 3:], axis=1)
            if np.any(qn < 1e-9):
                raise VizError(f"poses[{name!r}]: quaternion (columns 3..6) has zero norm at {int(np.sum(qn < 1e-9))} samples")
            arr = arr.copy()
            arr[:, 3:] /= qn[:, None]
            arr.setflags(write=False)
            poses[str(name)] = arr
        shapes = list(self.shapes)
        if not all(isinstance(s, BodyShape) for s in shapes):
            raise VizError("shapes: expected a list of BodyShape")
        names = [s.name for s in shapes]
        if len(set(names)) != len(names):
            raise VizError(f"shapes: body names must be unique, got {names}")
        if set(names) != set(poses):
            raise VizError(f"shapes: expected one shape per body in poses; without a shape: "
                           f"{sorted(set(poses) - set(names))}, without poses: {sorted(set(names) - set(poses))}")
        terrain = self.terrain
        if terrain is not None:
            if len(terrain) != 3:
                raise VizError("terrain: expected a tuple (x_m (nx,), y_m (ny,), z_m (ny, nx))")
            x = as_array("terrain x_m", terrain[0], ndim=1)
            y = as_array("terrain y_m", terrain[1], ndim=1)
            z = as_array("terrain z_m", terrain[2], shape=(y.size, x.size))
            for label, g in (("x_m", x), ("y_m", y)):
                if g.size < 2 or np.any(np.diff(g) <= 0):
                    raise VizError(f"terrain {label}: expected at least 2 strictly increasing values (m), got {g.size}")
            for a in (x, y, z):
                a.setflags(write=False)
            terrain = (x, y, z)
        k = float(self.vertical_exaggeration)
        if not (math.isfinite(k) and k > 0):
            raise VizError(f"vertical_exaggeration: expected a finite factor > 0, got {self.vertical_exaggeration!r}")
        t = t.copy()
        t.setflags(write=False)
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "shapes", shapes)
        object.__setattr__(self, "terrain", terrain)
        object.__setattr__(self, "vertical_exaggeration", k)
        object.__setattr__(self, "title", str(self.title))
        object.__setattr__(self, "_names", tuple(names))

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] - self.times_s[0])


# --- quaternions, scalar first (w, x, y, z) as meshcat and MuJoCo: scipy's Rotation

def _rot(q):
    return transform.Rotation.from_quat(np.asarray(q, float), scalar_first=True)


def _qcontinuous(q):
    """Flip signs so consecutive quaternions lie in the same hemisphere (three.js
    interpolates the raw components between keyframes; scipy has no such step)."""
    q = q.copy()
    flips = np.cumsum(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0) % 2
    q[1:][flips == 1] *= -1
    return q


def resample_poses(times_s, poses, *, fps: float = 30.0):
    """Poses at a steady frame rate.

    Parameters
    ----------
    times_s : (n_time,) array, s
    poses : (n_time, 7) array
        ``[x, y, z, qw, qx, qy, qz]``.
    fps : float
        Frames per second.

    Returns
    -------
    frame_times_s : (n_frame,) array
        ``times_s[0] + k / fps`` for every frame inside the record.
    frame_poses : (n_frame, 7) array
        Positions interpolated linearly, attitudes by spherical linear
        interpolation (scipy's Slerp).
    """
    t = as_array("times_s", times_s, ndim=1)
    p = as_array("poses", poses, shape=(t.size, 7))
    if not (math.isfinite(fps) and fps > 0):
        raise VizError(f"fps: expected frames per second > 0, got {fps!r}")
    n_frame = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    tf = t[0] + np.arange(n_frame) / fps
    out = np.empty((n_frame, 7))
    for c in range(3):
        out[:, c] = np.interp(tf, t, p[:, c])
    # Slerp reads only the two samples around each frame (its own interval rule:
    # searchsorted left, t[0] in the first): keep just those, the same arithmetic on
    # fewer rotations when the record is finer than the frames (a rollout's 100 Hz)
    i = np.clip(np.searchsorted(t, tf) - 1, 0, t.size - 2)
    keep = np.unique(np.concatenate([i, i + 1]))
    out[:, 3:] = transform.Slerp(t[keep], _rot(p[keep, 3:]))(tf).as_quat(scalar_first=True)
    return tf, out


def exaggerate_poses(poses, factor: float, *, z_ref: float | None = None):
    """Scale vertical motion and tilt about the mean pose by ``factor``.

    z becomes ``mean(z) + factor * (z - mean(z))``; the attitude relative to the
    mean attitude (world frame) has its roll/pitch components (x, y of the
    rotation vector) scaled by ``factor``, yaw unchanged. x and y are unchanged.

    Parameters
    ----------
    poses : (n, 7) array ``[x, y, z, qw, qx, qy, qz]``
    factor : float
    z_ref : float, optional
        Centre for the vertical scaling instead of the mean z, m.

    Returns
    -------
    (n, 7) array
    """
    p = np.array(poses, dtype=float)
    if factor == 1.0:
        return p
    zc = float(np.mean(p[:, 2])) if z_ref is None else float(z_ref)
    p[:, 2] = zc + factor * (p[:, 2] - zc)
    r = _rot(p[:, 3:])
    rm = r.mean()                       # chordal mean attitude (sign-free)
    rv = (r * rm.inv()).as_rotvec()
    rv[:, :2] *= factor
    p[:, 3:] = (transform.Rotation.from_rotvec(rv) * rm).as_quat(scalar_first=True)
    return p


# --- terrain ------------------------------------------------------------------

def _bilinear(x, y, z, px, py):
    """Heights of grid (x, y, z[ny, nx]) at points, clamped to the grid, m."""
    px = np.clip(px, x[0], x[-1])
    py = np.clip(py, y[0], y[-1])
    i = np.clip(np.searchsorted(x, px) - 1, 0, x.size - 2)
    j = np.clip(np.searchsorted(y, py) - 1, 0, y.size - 2)
    fx = (px - x[i]) / (x[i + 1] - x[i])
    fy = (py - y[j]) / (y[j + 1] - y[j])
    return ((1 - fx) * (1 - fy) * z[j, i] + fx * (1 - fy) * z[j, i + 1]
            + (1 - fx) * fy * z[j + 1, i] + fx * fy * z[j + 1, i + 1])


def _block_mean(a, step, axis):
    starts = np.arange(0, a.shape[axis], step)
    counts = np.diff(np.append(starts, a.shape[axis]))
    shape = [1] * a.ndim
    shape[axis] = -1
    return np.add.reduceat(a, starts, axis=axis) / counts.reshape(shape)


# Height colour ramp (fraction of relief -> RGB 0..1): dark green, olive, brown, tan.
_RAMP = np.array([[0.00, 0.16, 0.30, 0.14],
                  [0.35, 0.36, 0.45, 0.20],
                  [0.70, 0.52, 0.40, 0.24],
                  [1.00, 0.80, 0.72, 0.55]])


def terrain_mesh(x_m, y_m, z_m, *, bounds_m=None, max_vertices: int = _MAX_TERRAIN_VERTICES,
                 exaggeration: float = 1.0, z_ref_m: float | None = None):
    """Triangle mesh of a heightfield, cropped and block-averaged, coloured by height.

    Parameters
    ----------
    x_m : (nx,) array, m
    y_m : (ny,) array, m
    z_m : (ny, nx) array, m
    bounds_m : (x_lo, x_hi, y_lo, y_hi), optional
        Crop to this rectangle (grid points inside it plus one on each side).
    max_vertices : int
        The grid is averaged over blocks of whole cells (about square on the
        ground) until it has at most this many vertices. Block means, not point
        samples, so short waves average out instead of aliasing.
    exaggeration : float
        Relief factor about ``z_ref_m``.
    z_ref_m : float, optional
        Centre for the exaggeration; default the mean height of the crop.

    Returns
    -------
    trimesh.Trimesh
        Vertices in m (world frame), faces wound counter-clockwise seen from +z,
        per-vertex RGBA colours.
    """
    import trimesh

    x = as_array("x_m", x_m, ndim=1)
    y = as_array("y_m", y_m, ndim=1)
    z = as_array("z_m", z_m, shape=(y.size, x.size))
    if max_vertices < 4:
        raise VizError(f"max_vertices: expected at least 4, got {max_vertices}")
    i0, i1, j0, j1 = 0, x.size, 0, y.size
    if bounds_m is not None:
        x_lo, x_hi, y_lo, y_hi = (float(b) for b in bounds_m)
        i0 = max(int(np.searchsorted(x, x_lo, side="right")) - 1, 0)
        i1 = min(int(np.searchsorted(x, x_hi, side="left")) + 1, x.size)
        j0 = max(int(np.searchsorted(y, y_lo, side="right")) - 1, 0)
        j1 = min(int(np.searchsorted(y, y_hi, side="left")) + 1, y.size)
        if i1 - i0 < 2 or j1 - j0 < 2:
            raise VizError(f"bounds_m: {bounds_m} leaves less than 2x2 grid points of the terrain "
                           f"(x {x[0]:.3g}..{x[-1]:.3g} m, y {y[0]:.3g}..{y[-1]:.3g} m)")
    # Square-ish blocks: step counts in x and y that give a similar ground spacing.
    nx, ny = i1 - i0, j1 - j0
    dx = (x[i1 - 1] - x[i0]) / (nx - 1)
    dy = (y[j1 - 1] - y[j0]) / (ny - 1)
    h = math.sqrt((x[i1 - 1] - x[i0]) * (y[j1 - 1] - y[j0]) / max_vertices)
    sx, sy = max(1, round(h / dx)), max(1, round(h / dy))
    while math.ceil(nx / sx) * math.ceil(ny / sy) > max_vertices:
        if nx / sx >= ny / sy:
            sx += 1
        else:
            sy += 1
    # A block mean sits mid-block: widen the crop by half a block on each side
    # (where the grid has it) so the mesh still covers the bounds.
    if bounds_m is not None:
        i0, i1 = max(i0 - sx // 2, 0), min(i1 + sx // 2, x.size)
        j0, j1 = max(j0 - sy // 2, 0), min(j1 + sy // 2, y.size)
    x, y, z = x[i0:i1], y[j0:j1], z[j0:j1, i0:i1]
    if sx > 1:
        x, z = _block_mean(x, sx, 0), _block_mean(z, sx, 1)
    if sy > 1:
        y, z = _block_mean(y, sy, 0), _block_mean(z, sy, 0)
    zc = float(np.mean(z)) if z_ref_m is None else float(z_ref_m)
    z = zc + exaggeration * (z - zc)
    ny, nx = z.shape
    gx, gy = np.meshgrid(x, y)
    vertices = np.column_stack([gx.ravel(), gy.ravel(), z.ravel()])
    idx = np.arange(nx * ny).reshape(ny, nx)
    v00, v10 = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    v01, v11 = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])])
    span = float(np.ptp(z))
    frac = (z.ravel() - z.min()) / span if span > 0 else np.full(z.size, 0.5)
    rgb = np.column_stack([np.interp(frac, _RAMP[:, 0], _RAMP[:, c]) for c in (1, 2, 3)])
    rgba = np.column_stack([np.round(rgb * 255), np.full(z.size, 255)]).astype(np.uint8)
    return trimesh.Trimesh(vertices=vertices, faces=faces, vertex_colors=rgba, process=False)


# --- scene commands -----------------------------------------------------------

@dataclass(frozen=True)
class _Scene:
    commands: list          # packed meshcat commands (msgpack bytes), in order
    title: str
    label: str              # the on-screen statement of scale
    t0_s: float
    duration_s: float


def _det_uuid(*parts) -> str:
    # Deterministic ids, so the same playback gives the same file.
    return str(uuid.uuid5(uuid.NAMESPACE_URL, "skidder-viz:" + "/".join(map(str, parts))))


def _scale_label(k: float) -> str:
    if k == 1.0:
        return "true scale"
    return f"vertical motion and terrain relief exaggerated \u00d7{k:g}"


def _import_meshcat():
    # meshcat/__init__ imports its zmq server module, which imports a pyzmq
    # module deprecated since pyzmq 17; that warning is meshcat's, not ours.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
    return meshcat


def load_libraries() -> None:
    """Import what viz loads on first use: matplotlib with its Agg and SVG backends and
    the PNG writer, meshcat, trimesh, u-msgpack (~0.6 s of CPU together). Call it ahead where a
    core is spare, e.g. on a side thread while an engine steps, so that the first scene or
    figure does not wait for them; nothing else changes."""
    import importlib

    _import_meshcat()
    for name in ("scipy.spatial.transform", "matplotlib.figure", "meshcat.geometry", "meshcat.animation",
                 "meshcat.commands", "trimesh", "umsgpack", "matplotlib.backends.backend_agg",
                 "matplotlib.backends.backend_svg", "PIL.PngImagePlugin"):
        importlib.import_module(name)


def _ext(obj):
    # meshcat's lower() wraps typed arrays in umsgpack.Ext; msgpack writes the same
    # ext record from its own type
    import umsgpack

    if isinstance(obj, umsgpack.Ext):
        return msgpack.ExtType(obj.type, obj.data)
    raise TypeError(f"cannot pack a {type(obj).__name__} into a meshcat command")


def _pack_command(cmd) -> bytes:
    """One meshcat command (``SetObject``, ``SetAnimation`` ...) as msgpack bytes, floats
    as float32.

    The compiled ``msgpack`` packer writes the same bytes as meshcat's own (pure-Python)
    umsgpack with ``force_float_precision="single"``, about 20 times faster
    (tests/test_viz.py ``test_packed_commands_match_umsgpack``).
    """
    return msgpack.packb(cmd.lower(), use_single_float=True, default=_ext)


def build_scene(playback: Playback, *, fps: float = 30.0) -> _Scene:
    """meshcat commands for ``playback``: terrain, bodies, first pose, animation."""
    _import_meshcat()
    from meshcat import geometry as g
    from meshcat.animation import Animation, AnimationClip, AnimationTrack
    from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
    from meshcat.path import Path as MPath

    if not (math.isfinite(fps) and 0 < fps <= 240):
        raise VizError(f"fps: expected 0 < fps <= 240 frames per second, got {fps!r}")
    k = playback.vertical_exaggeration
    shapes = {s.name: s for s in playback.shapes}
    frames = {}
    for name in playback._names:
        tf, p = resample_poses(playback.times_s, playback.poses[name], fps=fps)
        frames[name] = p
    all_xyz = np.concatenate([p[:, :3] for p in frames.values()])

    terrain = playback.terrain
    z_ref = None
    if terrain is not None:
        x, y, z = terrain
        # Centre the relief exaggeration on the ground under the bodies, so a
        # body's mean clearance above it is kept (see docs/viewer.md).
        z_ref = float(np.mean(_bilinear(x, y, z, all_xyz[:, 0], all_xyz[:, 1])))
    if k != 1.0:
        frames = {n: exaggerate_poses(p, k) for n, p in frames.items()}

    def path(*parts):
        return MPath(tuple(p for part in parts for p in part.strip("/").split("/")))

    cmds = [
        _pack_command(SetProperty("visible", False, path("Grid"))),
        _pack_command(SetProperty("visible", False, path("Axes"))),
    ]
    margin = 2.0 + max(s.half_extent_m for s in playback.shapes)
    if terrain is not None:
        bounds = (all_xyz[:, 0].min() - margin, all_xyz[:, 0].max() + margin,
                  all_xyz[:, 1].min() - margin, all_xyz[:, 1].max() + margin)
        mesh = terrain_mesh(*terrain, bounds_m=bounds, exaggeration=k, z_ref_m=z_ref)
        geom = g.TriangularMeshGeometry(mesh.vertices, mesh.faces,
                                        color=mesh.visual.vertex_colors[:, :3] / 255.0)
        mat = g.MeshLambertMaterial(vertexColors=True)
        obj = g.Mesh(geom, mat)
        geom.uuid, mat.uuid, obj.uuid = (_det_uuid("terrain", s) for s in ("geometry", "material", "object"))
        cmds.append(_pack_command(SetObject(obj, path=path(_ROOT, "terrain"))))

    for name in playback._names:
        s = shapes[name]
        if s.kind == "box":
            geom = g.Box(list(s.size))
        elif s.kind == "cylinder":
            geom = g.Cylinder(s.size[1], radius=s.size[0])   # three.js cylinder axis is local y
            geom.radialSegments = 32
        else:
            geom = g.Sphere(s.size[0])
        mat = g.MeshPhongMaterial(color=int(s.color), opacity=float(s.opacity))
        obj = g.Mesh(geom, mat)
        geom.uuid, mat.uuid, obj.uuid = (_det_uuid("body", name, x) for x in ("geometry", "material", "object"))
        p = path(_ROOT, "bodies", name)
        cmds.append(_pack_command(SetObject(obj, path=p)))
        cmds.append(_pack_command(SetTransform(_pose_matrix(frames[name][0]), p)))

    # The scene follows the vehicle: the root frame moves by minus the bodies'
    # horizontal centroid, so the camera and its orbit target stay on the
    # vehicle while the terrain scrolls under it.
    centroid = np.mean(np.stack([p[:, :3] for p in frames.values()]), axis=0)
    z_mid = float(np.mean(centroid[:, 2]))
    root_pos = np.column_stack([-centroid[:, 0], -centroid[:, 1], np.full(len(centroid), -z_mid)])
    n_frame = len(centroid)
    frame_idx = list(range(n_frame))       # key times in frames; the clip's fps makes them seconds

    clips = {}
    clips[path(_ROOT)] = AnimationClip(
        tracks={"position": AnimationTrack("position", "vector3", frame_idx, root_pos.tolist())},
        fps=fps, name="follow")
    for name in playback._names:
        p = frames[name]
        quat_xyzw = _qcontinuous(p[:, 3:])[:, [1, 2, 3, 0]]   # three.js order
        clips[path(_ROOT, "bodies", name)] = AnimationClip(
            tracks={"position": AnimationTrack("position", "vector3", frame_idx, p[:, :3].tolist()),
                    "quaternion": AnimationTrack("quaternion", "quaternion", frame_idx, quat_xyzw.tolist())},
            fps=fps, name=name)
    cmds.append(_pack_command(SetTransform(_translation(root_pos[0]), path(_ROOT))))

    # Camera: behind-left of the vehicle, above it, at a distance set by its size.
    first = np.stack([frames[n][0, :3] for n in playback._names]) - centroid[0]
    reach = float(np.max(np.linalg.norm(first, axis=1))) + max(s.half_extent_m for s in playback.shapes)
    size = max(2.0 * reach, 1.0)   # m, about the vehicle's length
    cam_world = np.array([-0.6 * size, 0.85 * size, 0.4 * size])
    cam_local = [cam_world[0], cam_world[2], -cam_world[1]]   # meshcat's camera frame is y-up
    cmds.append(_pack_command(SetProperty("position", [float(c) for c in cam_local],
                                 path("Cameras", "default", "rotated", "<object>"))))
    # Infinite repetitions: the clip loops until the page is closed.
    cmds.append(_pack_command(SetAnimation(Animation(clips=clips, default_framerate=fps), play=True,
                                  repetitions=math.inf)))
    return _Scene(commands=cmds, title=playback.title, label=_scale_label(k),
                  t0_s=float(playback.times_s[0]), duration_s=(n_frame - 1) / fps)


def _translation(xyz):
    m = np.eye(4)
    m[:3, 3] = xyz
    return m


def _pose_matrix(pose):
    w, x, y, z = pose[3:]
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = pose[:3]
    return m


# --- HTML ---------------------------------------------------------------------

def _viewer_js() -> str:
    meshcat = _import_meshcat()
    js = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
    # Inline in a <script> element: a literal "</script" would end it early.
    return js.replace("</script", "<\\/script")


_STYLE = """
body { margin: 0; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#skidder-overlay { position: fixed; left: 10px; top: 10px; z-index: 10; pointer-events: none;
  font: 14px/1.35 sans-serif; color: #fff; background: rgba(0, 0, 0, 0.55);
  padding: 6px 10px; border-radius: 4px; }
#skidder-overlay .title { font-weight: bold; }
"""

# Decode the commands in order, synchronously (meshcat's own export uses one
# fetch() of a data: URL per command, which may run out of order).
_PLAYER_JS = """
function skidderBytes(s) {
  var bin = atob(s), a = new Uint8Array(bin.length);
  for (var i = 0; i < bin.length; i++) a[i] = bin.charCodeAt(i);
  return a;
}
function skidderClock(t0) {
  var el = document.getElementById("skidder-time");
  setInterval(function () {
    if (window.skidderStopped) { el.textContent = "viewer stopped"; return; }
    var acts = viewer.animator ? viewer.animator.actions : [];
    if (acts.length) el.textContent = "t = " + (t0 + acts[0].time).toFixed(1) + " s";
  }, 100);
}
"""


def _overlay_html(scene: _Scene) -> str:
    title = f'<div class="title">{html.escape(scene.title)}</div>' if scene.title else ""
    return (f'<div id="skidder-overlay">{title}<div id="skidder-scale">{html.escape(scene.label)}</div>'
            f'<div id="skidder-time">t = {scene.t0_s:.1f} s</div></div>')


def _page(scene: _Scene, *, body_script: str, viewer_js_tag: str) -> str:
    doc_title = html.escape(" \u2014 ".join(x for x in (scene.title or "skidder playback", scene.label) if x))
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{doc_title}</title>
<style>{_STYLE}</style>
</head>
<body>
<div id="meshcat-pane"></div>
{_overlay_html(scene)}
{viewer_js_tag}
<script>
{_PLAYER_JS}
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{body_script}
skidderClock({scene.t0_s!r});
</script>
</body>
</html>
"""


def playback_html(playback: Playback, *, fps: float = 30.0) -> str:
    """One self-contained HTML page that plays ``playback`` offline, looping.

    meshcat's viewer script and the scene are inlined; the page loads nothing
    over the network. The animation starts on load at real-time speed.
    """
    scene = build_scene(playback, fps=fps)
    encoded = json.dumps([base64.b64encode(c).decode("ascii") for c in scene.commands])
    body = ("var skidderCommands = " + encoded + ";\n"
            "for (var c of skidderCommands) viewer.handle_command_bytearray(skidderBytes(c));")
    return _page(scene, body_script=body, viewer_js_tag=f"<script>\n{_viewer_js()}\n</script>")
