"""fruitcloud.read_cameras against pycolmap (the peer) on a COLMAP text model."""

import numpy as np
import pytest

import fruitcloud


def _write_model(d):
    (d / "cameras.txt").write_text(
        "# Camera list\n"
        "1 SIMPLE_RADIAL 640 427 517.0 320.5 213.5 -0.05\n"
        "2 OPENCV 800 600 610.0 612.0 401.0 299.0 -0.1 0.02 0.001 -0.002\n"
    )
    rng = np.random.default_rng(3)
    lines = ["# Image list"]
    for i in range(1, 6):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        t = rng.normal(size=3) * 2.0
        cam = 1 + i % 2
        lines.append(f"{i} {q[0]} {q[1]} {q[2]} {q[3]} {t[0]} {t[1]} {t[2]} {cam} IMG_{i:04d}.png")
        lines.append("")
    (d / "images.txt").write_text("\n".join(lines) + "\n")
    (d / "points3D.txt").write_text("# 3D point list\n")


def test_read_cameras_equals_pycolmap(tmp_path):
    pycolmap = pytest.importorskip("pycolmap")
    _write_model(tmp_path)
    ours = {c["image_name"]: c for c in fruitcloud.read_cameras(tmp_path)}
    rec = pycolmap.Reconstruction(str(tmp_path))
    assert len(ours) == len(rec.images) == 5
    for img in rec.images.values():
        c = ours[img.name]
        cam = rec.cameras[img.camera_id]
        assert (c["width"], c["height"]) == (cam.width, cam.height)
        assert c["model"] == cam.model.name
        np.testing.assert_allclose(c["params"], cam.params, rtol=0, atol=1e-12)
        pose = img.cam_from_world() if callable(img.cam_from_world) else img.cam_from_world
        np.testing.assert_allclose(c["rotation"], pose.rotation.matrix(), atol=1e-12)
        np.testing.assert_allclose(c["translation"], pose.translation, atol=1e-12)
        np.testing.assert_allclose(c["center"], img.projection_center(), atol=1e-9)


def test_read_cameras_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        fruitcloud.read_cameras(tmp_path / "missing")
    (tmp_path / "cameras.txt").write_text("1 NOT_A_MODEL 10 10 1 2 3\n")
    (tmp_path / "images.txt").write_text("")
    (tmp_path / "points3D.txt").write_text("")
    with pytest.raises(ValueError):
        fruitcloud.read_cameras(tmp_path)
