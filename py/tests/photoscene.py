"""A synthetic photo set for the multi-view (P7) tests: red fruit spheres among green leaves in
front of a background wall, photographed by a row of pinhole cameras (COLMAP text model), with
the structure-from-motion-like cloud (the camera-facing surface points) and GRAP ground-truth
annotations. Rendering is exact ray casting, so every photo agrees with the cloud.

What the scene holds, so that the pipeline's metrics are not trivially perfect:
- fruits seen by every camera, fruits partly hidden by leaves, one fruit entirely hidden behind a
  big leaf (in the ground truth, no cloud points: a missed detection);
- a red marker painted on the wall (red in the photos, not a fruit: a false positive unless the
  false-positive model drops it).
"""

import numpy as np

F, W, H = 500.0, 640, 480
CAM_X = [-0.45, -0.3, -0.15, 0.0, 0.15, 0.3, 0.45]
CAM_Y = [0.0, 0.02, -0.02, 0.0, 0.02, -0.02, 0.0]
WALL_Z = 4.0
RED, GREEN, LEAF, WALL = (200, 30, 30), (40, 120, 40), (30, 90, 20), (90, 110, 80)

# (centre, radius)
FRUITS = [
    ((-0.35, -0.20, 2.8), 0.045),
    ((-0.10, 0.10, 3.0), 0.040),
    ((0.05, -0.15, 2.9), 0.050),
    ((0.25, 0.18, 3.1), 0.045),
    ((0.40, -0.05, 2.7), 0.040),
    ((-0.20, 0.25, 3.2), 0.050),
    ((0.15, 0.02, 3.05), 0.042),   # partly behind the leaf below
    ((-0.02, 0.30, 3.4), 0.045),   # entirely behind the big leaf: annotated, never seen
]
LEAVES = [
    ((0.16, 0.0, 2.75), 0.03),
    ((-0.02, 0.30, 3.0), 0.16),    # the big leaf
    ((-0.30, 0.05, 2.6), 0.05),
]
MARKER = ((0.55, 0.32), 0.06)      # red disc painted on the wall: (x, y) centre, radius


def camera_centres():
    return [np.array([cx, cy, 0.0]) for cx, cy in zip(CAM_X, CAM_Y)]


def write_colmap(d):
    """COLMAP text model: R = I, t = −C (cameras looking along +z)."""
    d.mkdir(parents=True, exist_ok=True)
    (d / "cameras.txt").write_text(f"1 PINHOLE {W} {H} {F} {F} {W / 2} {H / 2}\n")
    lines = []
    for i, c in enumerate(camera_centres()):
        lines.append(f"{i + 1} 1 0 0 0 {-c[0]} {-c[1]} {-c[2]} 1 img{i}.png\n\n")
    (d / "images.txt").write_text("".join(lines))
    (d / "points3D.txt").write_text("")
    return d


def _ray_spheres(origin, dirs, spheres):
    """Nearest hit distance and sphere index per ray (inf / −1 when none)."""
    best = np.full(len(dirs), np.inf)
    idx = np.full(len(dirs), -1)
    for k, (c, r) in enumerate(spheres):
        oc = origin - np.asarray(c)
        b = dirs @ oc
        disc = b * b - (oc @ oc - r * r)
        ok = disc >= 0
        t = np.where(ok, -b - np.sqrt(np.where(ok, disc, 0.0)), np.inf)
        t = np.where(t > 1e-9, t, np.inf)
        closer = t < best
        best[closer] = t[closer]
        idx[closer] = k
    return best, idx


def render(centre):
    """The RGB photo seen from a camera at ``centre`` (exact ray casting, one ray per pixel)."""
    v, u = np.mgrid[0:H, 0:W] + 0.5
    dirs = np.stack([(u - W / 2) / F, (v - H / 2) / F, np.ones_like(u)], axis=-1).reshape(-1, 3)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    spheres = FRUITS + LEAVES
    t, k = _ray_spheres(centre, dirs, spheres)
    img = np.empty((len(dirs), 3), np.uint8)
    img[:] = WALL
    t_wall = (WALL_Z - centre[2]) / dirs[:, 2]
    hit = centre + t_wall[:, None] * dirs
    (mx, my), mr = MARKER
    on_marker = (hit[:, 0] - mx) ** 2 + (hit[:, 1] - my) ** 2 <= mr * mr
    img[on_marker] = RED
    is_fruit = (k >= 0) & (k < len(FRUITS)) & (t < t_wall)
    is_leaf = (k >= len(FRUITS)) & (t < t_wall)
    img[is_fruit] = RED
    img[is_leaf] = LEAF
    return img.reshape(H, W, 3)


def cloud(seed=5):
    """The SfM-like cloud: surface points of every sphere and the wall that some camera sees."""
    rng = np.random.default_rng(seed)
    cams = camera_centres()
    parts = []
    for c, r in FRUITS + LEAVES:
        d = rng.normal(size=(4000, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        parts.append(np.asarray(c) + r * d)
    (mx, my), mr = MARKER
    wall = np.column_stack([rng.uniform(-1.5, 1.5, 12000), rng.uniform(-1.0, 1.0, 12000), np.full(12000, WALL_Z)])
    ang, rad = rng.uniform(0, 2 * np.pi, 1500), mr * np.sqrt(rng.uniform(0, 1, 1500))
    marker = np.column_stack([mx + rad * np.cos(ang), my + rad * np.sin(ang), np.full(1500, WALL_Z)])
    pts = np.vstack(parts + [wall, marker])
    # Keep the points that at least one camera sees (the ones SfM would reconstruct).
    seen = np.zeros(len(pts), bool)
    spheres = FRUITS + LEAVES
    for c in cams:
        d = pts - c
        dist = np.linalg.norm(d, axis=1)
        t, _ = _ray_spheres(c, d / dist[:, None], spheres)
        seen |= t >= dist - 1e-6
    pts = pts[seen]
    return {"x": pts[:, 0].copy(), "y": pts[:, 1].copy(), "z": pts[:, 2].copy()}


def write_gt(d):
    """GRAP annotations (one TXT per fruit: the centre, then the 8 box corners)."""
    d.mkdir(parents=True, exist_ok=True)
    for i, (c, r) in enumerate(FRUITS):
        rows = [c] + [tuple(c[k] + (r if (corner >> k) & 1 else -r) for k in range(3)) for corner in range(8)]
        (d / f"fruit{i + 1:02d}.txt").write_text("".join(f"{x:.4f} {y:.4f} {z:.4f}\n" for x, y, z in rows))
    return d


def images():
    return {f"img{i}.png": render(c) for i, c in enumerate(camera_centres())}
