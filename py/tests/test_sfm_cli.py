"""The SfM pipeline end to end — photos → colour-threshold segmenter → tiling/stitching →
projection → detections → metrics — in Python (`fruitcloud.sfm.detect`) equals the command line
(`fruitcloud project --gt`) run on the masks the segmenter produced."""

import json
import subprocess

import numpy as np
import pytest

import fruitcloud
from fruitcloud import segment, sfm

import photoscene

# Overlapping tiles smaller than the photo, so stitching merges fruits cut by tile borders.
TILING = '{"tile_width": 256, "tile_height": 256, "nx": 3, "ny": 2, "merge_threshold": 0.5}'


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("photoset")
    cams = photoscene.write_colmap(d / "sparse")
    gt = photoscene.write_gt(d / "gt")
    fruitcloud.write_cloud(d / "cloud.ply", photoscene.cloud())
    # The cloud exactly as the CLI will read it.
    cloud = fruitcloud.read_cloud(d / "cloud.ply")
    return {"dir": d, "cameras": cams, "gt": gt, "cloud": cloud, "images": photoscene.images()}


def run_cli(bin_, scene, masks_dir, out, fp_model, preset):
    args = [bin_, "project", "--cameras", str(scene["cameras"]),
            "--masks", str(masks_dir), "--cloud", str(scene["dir"] / "cloud.ply"),
            "--gt", str(scene["gt"]), "-o", str(out), "--json"]
    if preset is not None:
        args += ["--preset", preset]
    if fp_model is not None:
        args += ["--fp-model", fp_model]
    p = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout), json.loads(out.read_text())["detections"]


# Python and the command line share their defaults (the transfer preset and its view-share
# filter, defined once in project::multiview) and every named variant.
@pytest.mark.parametrize("preset", [None, "paper"])
@pytest.mark.parametrize("fp_model", ["none", None])
def test_sfm_detect_equals_cli_project(scene, fruitcloud_bin, tmp_path, fp_model, preset):
    seg = segment.ColorThresholdSegmenter(min_area=20)
    py_fp = "default" if fp_model is None else fp_model
    a = sfm.detect(scene["images"], scene["cameras"], scene["cloud"], seg, tiles=TILING,
                   fp_model=py_fp, gt=scene["gt"], progress=False, preset=preset)
    masks_dir = tmp_path / "masks"
    paths = sfm.write_masks(a["masks"], masks_dir)
    assert len(paths) == len(scene["images"])
    # The masks on disk are the segmenter's, bit for bit.
    back = sfm.read_masks(masks_dir)
    for stem, (labels, scores) in a["masks"].items():
        assert np.array_equal(back[stem][0], labels) and back[stem][1] == scores

    summary, cli_dets = run_cli(fruitcloud_bin, scene, masks_dir, tmp_path / "dets.json", fp_model, preset)
    assert a["detections"] == cli_dets
    metrics = a["summary"].pop("metrics")
    assert metrics == summary["metrics"]
    assert a["summary"] == summary["summary"]

    # Not a trivial scene: fruits found, the hidden one missed, the wall marker detected unless
    # the false-positive model drops it.
    assert metrics["fruits"] == len(photoscene.FRUITS)
    assert metrics["tp"] >= len(photoscene.FRUITS) - 3, metrics
    if preset == "paper":
        # IoU association leaves a fruit seen in several photos as several detections.
        assert metrics["md"] >= 1, metrics
    if fp_model == "none":
        assert metrics["fp"] >= 1, metrics
    # The stitched masks merged the fruits cut by tile borders: one instance per visible fruit
    # disc at most (plus the marker), never a duplicate per tile.
    for labels, scores in a["masks"].values():
        assert len(scores) <= len(photoscene.FRUITS) + 1


def test_sfm_detect_untiled_equals_tiled_detections(scene):
    """With tiles merging cleanly, tiled segmentation finds the same 3D fruits as whole photos."""
    seg = segment.ColorThresholdSegmenter(min_area=20)
    tiled = sfm.detect(scene["images"], scene["cameras"], scene["cloud"], seg, tiles=TILING, fp_model=None,
                       progress=False)
    whole = sfm.detect(scene["images"], scene["cameras"], scene["cloud"], seg, tiles=None, fp_model=None,
                       progress=False)
    centres = lambda out: sorted(tuple(np.round(d["centroid"], 2)) for d in out["detections"])  # noqa: E731
    assert centres(tiled) == centres(whole)


def test_mask_files_round_trip_and_errors(tmp_path):
    labels = np.zeros((30, 40), np.uint16)
    labels[2:8, 3:9] = 7
    labels[10:20, 20:30] = 300  # > 255: written as a 16-bit PNG
    fruitcloud.write_mask(tmp_path / "a.png", labels, {7: 0.9, 300: 0.75})
    back, scores = fruitcloud.read_mask(tmp_path / "a.png")
    assert back.dtype == np.uint16 and np.array_equal(back, labels)
    assert scores == {7: 0.9, 300: 0.75}
    assert json.loads((tmp_path / "a.json").read_text())["detections"][0] == {"id": 7, "score": 0.9}
    with pytest.raises(ValueError):
        fruitcloud.write_mask(tmp_path / "b.png", labels.astype(np.float32), {})
    with pytest.raises(FileNotFoundError):
        fruitcloud.read_mask(tmp_path / "absent.png")
    (tmp_path / "bad.png").write_bytes(b"not a png at all")
    with pytest.raises(fruitcloud.FormatError):
        fruitcloud.read_mask(tmp_path / "bad.png")
