import numpy as np
import pytest

import fruitcloud


def tree_cloud(seed, n_apples=12):
    """A small synthetic tree: dense bright sphere shells (apples) in dim foliage."""
    rng = np.random.default_rng(seed)
    parts, refl = [], []
    for _ in range(n_apples):
        c = rng.uniform([0, 0, 0.6], [1.0, 0.8, 2.0])
        d = rng.normal(size=(400, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        parts.append(c + 0.04 * d)
        refl.append(rng.normal(75, 5, 400).clip(60.5, 100))
    parts.append(rng.uniform([0, 0, 0.5], [1.0, 0.8, 2.5], size=(20000, 3)))
    refl.append(rng.normal(30, 10, 20000).clip(0, 59))
    xyz = np.vstack(parts)
    return {"x": xyz[:, 0].copy(), "y": xyz[:, 1].copy(), "z": xyz[:, 2].copy(),
            "reflectance": np.concatenate(refl).astype(np.float32)}


@pytest.fixture
def tree_files(tmp_path):
    paths = []
    for i in range(3):
        p = tmp_path / f"Tree{i + 1:02d}_H1_n_E.ply"
        fruitcloud.write_cloud(p, tree_cloud(i))
        paths.append(p)
    return paths


def test_detect_finds_the_apples(tree_files):
    out = fruitcloud.detect(fruitcloud.read_cloud(tree_files[0]))
    assert 8 <= len(out["detections"]) <= 14
    assert out["summary"]["n_input"] == 12 * 400 + 20000


def test_dask_local_cluster_equals_local(tree_files):
    pytest.importorskip("dask.distributed")
    from fruitcloud import distributed

    local = [distributed.detect_tree(str(p)) for p in tree_files]
    with distributed.local_client(n_workers=2) as client:
        remote = distributed.detect_trees(tree_files, client=client)
    assert [r["path"] for r in remote] == [str(p) for p in tree_files]
    for a, b in zip(local, remote):
        assert a["detections"] == b["detections"]


def untimed(v):
    """A summary without its wall-clock fields (`seconds`), which no two runs share."""
    if isinstance(v, dict):
        return {k: untimed(x) for k, x in v.items() if k != "seconds"}
    if isinstance(v, list):
        return [untimed(x) for x in v]
    return v


@pytest.fixture(scope="module")
def simulated_row(tmp_path_factory):
    """A one-tree synthetic row scanned from both sides (two passes: pcap + GNSS TXT each)."""
    d = tmp_path_factory.mktemp("row")
    summary = fruitcloud.simulate(d, trees=1, seed=11, passes="h1-e,h1-w", mcap=False, truth_cloud=False)
    zone = fruitcloud.default_config("simulate")["scene"]["utm_zone"]
    passes = [(d / "lidar" / f"{p}.pcap", d / "gnss" / f"{p}.txt") for p in ("h1-e", "h1-w")]
    for lidar, gnss in passes:
        assert lidar.exists() and gnss.exists(), summary["files"]
    return {"dir": d, "summary": summary, "passes": passes, "config": {"gnss": {"utm_zone": f"{zone}N"}}}


def test_simulate_binding(simulated_row):
    s = simulated_row["summary"]
    assert s["trees"] == 1 and [p["name"] for p in s["passes"]] == ["h1-e", "h1-w"]
    assert s["fruits"] > 0
    with pytest.raises(ValueError):
        fruitcloud.simulate(simulated_row["dir"] / "x", passes="h9-q")
    with pytest.raises(ValueError):
        fruitcloud.simulate(simulated_row["dir"] / "x", config={"no_such_field": 1})


def test_dask_per_pass_equals_local(simulated_row):
    pytest.importorskip("dask.distributed")
    from fruitcloud import distributed

    cfg = simulated_row["config"]
    passes = simulated_row["passes"]
    local = [distributed.georeference_pass(str(a), str(b), config=cfg, detect={}) for a, b in passes]
    with distributed.local_client(n_workers=2) as client:
        remote = distributed.georeference_passes(passes, config=cfg, detect={}, client=client)
    assert [r["lidar"] for r in remote] == [str(a) for a, _ in passes]
    for a, b in zip(local, remote):
        assert a["summary"] == b["summary"]
        assert a["detections"] == b["detections"]
        assert untimed(a["detect_summary"]) == untimed(b["detect_summary"])
        assert sorted(a["cloud"]) == sorted(b["cloud"])
        for k in a["cloud"]:
            assert np.array_equal(a["cloud"][k], b["cloud"][k]), k
    # Both sides of the tree were georeferenced into the same place.
    assert all(len(r["cloud"]["x"]) > 1000 for r in remote)


def test_dask_per_photo_batch_equals_local(tmp_path):
    pytest.importorskip("dask.distributed")
    import photoscene
    from fruitcloud import distributed, segment, sfm

    cams = photoscene.write_colmap(tmp_path / "sparse")
    cloud = photoscene.cloud()
    images = photoscene.images()
    seg = segment.ColorThresholdSegmenter(min_area=20)
    local = sfm.detect(images, cams, cloud, seg, tiles=None, fp_model=None, progress=False)
    with distributed.local_client(n_workers=2) as client:
        remote = sfm.detect(images, cams, cloud, seg, tiles=None, fp_model=None, progress=False,
                            client=client, batch_size=3)
    assert list(remote["masks"]) == list(local["masks"])
    for stem in local["masks"]:
        assert np.array_equal(local["masks"][stem][0], remote["masks"][stem][0])
        assert local["masks"][stem][1] == remote["masks"][stem][1]
    assert remote["detections"] == local["detections"] and len(local["detections"]) >= 5
