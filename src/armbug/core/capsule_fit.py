"""Conservative capsules round a link's collision geometry, and the mesh files it is read from,
in pure numpy (no PyBullet): `fit_capsules` encloses a vertex cloud by capsules whose union holds
its convex hull; `link_collision_vertices` reads a URDF link's collision meshes and primitives
into its frame; `ee_body_reach_m` is how far the EE body reaches from the EE point.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .urdf import UrdfArm, UrdfCollision, link_frames, rotation_rpy

CAPSULE_PAD_M = 0.002
"""Added all round every capsule [m]: PyBullet reports mesh distances ~1 mm inside the
convex hull of the mesh (its collision margin), which the pad covers."""
STL_HEADER_BYTES = 80
STL_TRIANGLE_BYTES = 50
PRIMITIVE_SAMPLES = 24
"""Points round a cylinder's or sphere's circles; the polygon they make lies inside the circle by
at most r (1 - cos(pi / 24)) = 0.9 % of r, which `primitive_vertices` pushes outwards."""


def read_stl_vertices(path: str) -> np.ndarray:
    """The vertices (k, 3) [file units, m here] of a binary or ASCII STL file."""
    with open(path, "rb") as fh:
        data = fh.read()
    if data[:5] == b"solid" and b"facet" in data[:400]:
        return _ascii_stl_vertices(data)
    count = int(np.frombuffer(data, dtype="<u4", count=1, offset=STL_HEADER_BYTES)[0])
    record = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    triangles = np.frombuffer(data, dtype=record, count=count, offset=STL_HEADER_BYTES + 4)
    return np.asarray(triangles["v"].reshape(-1, 3), dtype=float)


def fit_capsule(vertices: np.ndarray, pad_m: float = CAPSULE_PAD_M, axis: np.ndarray | None = None,
                centre: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """A capsule (end points a (3,), b (3,) [m], radius [m]) holding every vertex (k, 3), its
    axis the line through `centre` along `axis` (unit (3,); default the vertices' centroid and
    principal direction)."""
    if centre is None:
        centre = vertices.mean(axis=0)
    if axis is None:
        axis = np.linalg.svd(vertices - centre, full_matrices=False)[2][0]   # principal direction
    t = (vertices - centre) @ axis                                  # (k,) along the axis
    radial = np.sqrt(np.maximum(np.sum((vertices - centre) ** 2, axis=1) - t * t, 0.0))
    tight = float(radial.max())                                     # every vertex within `tight`
    reach = np.sqrt(np.maximum(tight * tight - radial * radial, 0.0))     # half-chord at each vertex
    t_a = float(np.min(t + reach))                                  # every vertex within a cap
    t_b = float(np.max(t - reach))
    if t_a > t_b:                                                   # a ball is enough
        t_a = t_b = 0.5 * (t_a + t_b)
    return centre + t_a * axis, centre + t_b * axis, tight + pad_m      # the pad all round


def slab_points(vertices: np.ndarray, axis: np.ndarray, t_low: float, t_high: float) -> np.ndarray:
    """Points (k, 3) whose convex hull holds conv(vertices) cut to the slab t_low <= t <= t_high
    along `axis` (t = vertices @ axis): the vertices inside the slab, and where every segment
    between two vertices crosses one of its planes (a superset of the hull's edges)."""
    t = vertices @ axis
    inside = (t >= t_low) & (t <= t_high)
    points = [vertices[inside]]
    for plane in (t_low, t_high):
        below, above = vertices[t < plane], vertices[t > plane]
        if below.size and above.size:
            t_below, t_above = below @ axis, above @ axis                 # (i,), (j,)
            frac = (plane - t_below)[:, None] / (t_above[None, :] - t_below[:, None])   # (i, j)
            cut = below[:, None, :] + frac[:, :, None] * (above[None, :, :] - below[:, None, :])
            points.append(cut.reshape(-1, 3))
    return np.vstack(points)


def fit_capsules(vertices: np.ndarray, pieces: int, pad_m: float = CAPSULE_PAD_M) -> list[
        tuple[np.ndarray, np.ndarray, float]]:
    """`pieces` capsules whose union holds conv(vertices): the hull cut into equal slabs along
    one axis, one capsule round each slab's part; of the candidate axes (the principal
    directions and the frame axes) the one giving the smallest largest radius."""
    centre = vertices.mean(axis=0)
    candidates = [*np.linalg.svd(vertices - centre, full_matrices=False)[2], *np.eye(3)]
    best: list[tuple[np.ndarray, np.ndarray, float]] = []
    best_volume = math.inf
    for axis in candidates:
        t = (vertices - centre) @ axis
        cuts = float(centre @ axis) + np.linspace(float(t.min()), float(t.max()), pieces + 1)
        capsules = [fit_capsule(slab_points(vertices, axis, float(lo), float(hi)), pad_m, axis, centre)
                    for lo, hi in zip(cuts[:-1], cuts[1:])]
        volume = max(c[2] for c in capsules)             # the largest radius decides, then volume
        volume += 1e-3 * sum(_capsule_volume_m3(*c) for c in capsules)
        if volume < best_volume:
            best, best_volume = capsules, volume
    return best


def _capsule_volume_m3(a: np.ndarray, b: np.ndarray, radius: float) -> float:
    """pi r^2 |b - a| + 4/3 pi r^3 [m^3]."""
    return math.pi * radius * radius * float(np.linalg.norm(b - a)) + 4.0 / 3.0 * math.pi * radius ** 3


def _ascii_stl_vertices(data: bytes) -> np.ndarray:
    rows = [line.split()[1:4] for line in data.decode("ascii", "replace").splitlines()
            if line.strip().startswith("vertex")]
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def read_obj_vertices(path: str) -> np.ndarray:
    """The vertices (k, 3) [file units] of a Wavefront OBJ file (every object in it)."""
    rows = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith("v "):
                rows.append(line.split()[1:4])
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def mesh_vertices(path: str) -> np.ndarray:
    """The vertices (k, 3) of an STL or OBJ mesh file; (0, 3) for another format."""
    lower = path.lower()
    if lower.endswith(".stl"):
        return read_stl_vertices(path)
    if lower.endswith(".obj"):
        return read_obj_vertices(path)
    return np.zeros((0, 3))


def primitive_vertices(collision: UrdfCollision) -> np.ndarray:
    """Points (k, 3) in the collision's own frame whose convex hull holds the primitive."""
    if collision.kind == "box":
        half = 0.5 * np.asarray(collision.size_m)
        corners: np.ndarray = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        return corners
    angles = np.linspace(0.0, 2.0 * math.pi, PRIMITIVE_SAMPLES, endpoint=False)
    grow = 1.0 / math.cos(math.pi / PRIMITIVE_SAMPLES)           # the polygon holds the circle
    if collision.kind == "sphere":
        r = collision.size_m[0] * grow * grow
        ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        points = [np.array([0.0, 0.0, 1.0]) * r, np.array([0.0, 0.0, -1.0]) * r]
        for lat in np.linspace(-0.5 * math.pi, 0.5 * math.pi, PRIMITIVE_SAMPLES // 2 + 1)[1:-1]:
            points.extend(np.column_stack([ring * r * math.cos(lat), np.full(len(ring), r * math.sin(lat))]))
        return np.asarray(points)
    radius, length = collision.size_m
    r = radius * grow
    ring = np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1)
    half = 0.5 * length + (radius * grow if collision.kind == "capsule" else 0.0)
    return np.vstack([np.column_stack([ring, np.full(len(ring), z)]) for z in (-half, half)])


def link_collision_vertices(arm: UrdfArm, link_name: str) -> np.ndarray:
    """Every collision vertex (k, 3) [m] of a link in its URDF frame (meshes scaled)."""
    parts = []
    for collision in arm.collisions.get(link_name, ()):
        if collision.kind == "mesh":
            vertices = mesh_vertices(collision.mesh_file or "") * np.asarray(collision.scale)
        else:
            vertices = primitive_vertices(collision)
        if vertices.size == 0:
            continue
        if any(collision.rpy_rad) or any(collision.xyz_m):
            vertices = vertices @ rotation_rpy(collision.rpy_rad).T + np.asarray(collision.xyz_m)
        parts.append(vertices)
    return np.vstack(parts) if parts else np.zeros((0, 3))


def ee_body_reach_m(arm: UrdfArm, q_rad: NDArray[np.float64], link_joint_count: tuple[int, ...],
                    num_joints: int) -> tuple[float, float]:
    """How far the EE body (every link the last joint carries rigidly) reaches from the EE point
    [m]: its collision vertices' farthest, and its capsules' (`fit_capsules`, one per link)."""
    frames = link_frames(arm, q_rad)
    ee = arm.link_index(arm.ee_link)
    rotation_ee, position_ee = frames[ee]
    mesh, capsule = 0.0, 0.0
    for k, count in enumerate(link_joint_count):
        if count != num_joints:
            continue
        vertices = link_collision_vertices(arm, arm.link_names[k])
        if vertices.size == 0:
            continue
        rotation, position = frames[k]
        in_ee = (vertices @ rotation.T + position - position_ee) @ rotation_ee      # (k, 3) EE frame
        mesh = max(mesh, float(np.max(np.linalg.norm(in_ee, axis=1))))
        for a, b, radius in fit_capsules(vertices, 1):
            for end in (a, b):
                world = rotation @ end + position - position_ee
                capsule = max(capsule, float(np.linalg.norm(world)) + radius)
    return mesh, capsule


SEGMENT_EPS = 1e-12


def segment_closest_points(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray,
                           q2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The closest points (m, 3), (m, 3) of m segment pairs p1-q1 and p2-q2 (each (m, 3)) [m]
    (Ericson, Real-Time Collision Detection, 5.1.9), vectorised."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = np.sum(d1 * d1, axis=1), np.sum(d2 * d2, axis=1)
    b, c, f = np.sum(d1 * d2, axis=1), np.sum(d1 * r, axis=1), np.sum(d2 * r, axis=1)
    denom = a * e - b * b
    safe_a, safe_e = np.maximum(a, SEGMENT_EPS), np.maximum(e, SEGMENT_EPS)
    s = np.where(denom > SEGMENT_EPS, np.clip((b * f - c * e) / np.maximum(denom, SEGMENT_EPS), 0.0, 1.0), 0.0)
    t = np.where(e > SEGMENT_EPS, (b * s + f) / safe_e, 0.0)
    s = np.where(t < 0.0, np.clip(-c / safe_a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / safe_a, 0.0, 1.0), s))
    s = np.where(e > SEGMENT_EPS, s, np.clip(-c / safe_a, 0.0, 1.0))     # second a point: its foot
    s = np.where(a > SEGMENT_EPS, s, 0.0)
    t = np.clip(t, 0.0, 1.0)
    return p1 + d1 * s[:, None], p2 + d2 * t[:, None]


def capsule_pair_rows(ends_a: tuple[np.ndarray, np.ndarray, np.ndarray], ends_b: tuple[np.ndarray, np.ndarray,
                      np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surface distances (m,) [m] and the closest surface points (m, 3), (m, 3) of m capsule pairs,
    each capsule given as (end a (m, 3), end b (m, 3), radius (m,)) in the world frame."""
    on_a, on_b = segment_closest_points(ends_a[0], ends_a[1], ends_b[0], ends_b[1])
    gap = on_a - on_b
    length = np.sqrt(np.sum(gap * gap, axis=1))
    unit = gap / np.maximum(length, SEGMENT_EPS)[:, None]
    return length - ends_a[2] - ends_b[2], on_a - unit * ends_a[2][:, None], on_b + unit * ends_b[2][:, None]


def _hull_points(vertices: np.ndarray) -> np.ndarray:
    """The vertices (k, 3) of the convex hull of `vertices` (all of them when qhull cannot build one:
    a flat or tiny set)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull: np.ndarray = vertices[ConvexHull(vertices).vertices]
        return hull
    except (QhullError, ValueError):
        return vertices


def hulls_touch(a_m: np.ndarray, b_m: np.ndarray) -> bool:
    """True when the convex hulls of the point sets a (m, 3) and b (k, 3) [m] share a point (what
    PyBullet collides): a linear feasibility problem, sum(l) = sum(u) = 1, l, u >= 0, a' l = b' u."""
    from scipy.optimize import linprog

    m, k = len(a_m), len(b_m)
    equality = np.zeros((5, m + k))
    equality[:3, :m], equality[:3, m:] = a_m.T, -b_m.T
    equality[3, :m], equality[4, m:] = 1.0, 1.0
    answer = linprog(np.zeros(m + k), A_eq=equality, b_eq=[0.0, 0.0, 0.0, 1.0, 1.0], bounds=(0.0, None),
                     method="highs")
    return bool(answer.status == 0)


def pairs_touching_at(arm: UrdfArm, q_rad: NDArray[np.float64],
                      pairs: tuple[tuple[int, int], ...]) -> tuple[tuple[int, int], ...]:
    """The link pairs (PyBullet indices, -1 the root) whose collision geometry's convex hulls touch
    at q [rad]: for a plain URDF arm at its home posture, the pairs that touch by design (a wrist
    whose meshes overlap), left out of the self checks as MoveIt's setup assistant disables its
    "default" collisions. The fitted capsules (which hold the hulls) screen out the far pairs."""
    frames = link_frames(arm, q_rad)
    world: dict[int, np.ndarray] = {}
    for k in {link for pair in pairs for link in pair}:
        vertices = link_collision_vertices(arm, arm.root if k < 0 else arm.link_names[k])
        rotation, position = (np.eye(3), np.zeros(3)) if k < 0 else frames[k]
        world[k] = _hull_points(vertices) @ rotation.T + position if vertices.size else vertices
    touching = []
    for a, b in pairs:
        if world[a].size == 0 or world[b].size == 0:
            continue
        ca, cb = fit_capsule(world[a], 0.0), fit_capsule(world[b], 0.0)
        gap = capsule_pair_rows((ca[0][None], ca[1][None], np.array([ca[2]])),
                                (cb[0][None], cb[1][None], np.array([cb[2]])))[0]
        if float(gap[0]) <= 0.0 and hulls_touch(world[a], world[b]):
            touching.append((a, b))
    return tuple(touching)
