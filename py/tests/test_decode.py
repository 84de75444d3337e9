import time

import numpy as np
import pytest

import fruitcloud

GRAP = "real/GRAP-UdL-AT_MTLS_velodyne_data_20frames_sample.pcap"
KEYS = ["x", "y", "z", "intensity", "laser_id", "azimuth_deg", "distance_m", "time_us", "return_type", "frame"]


def test_read_pcap_columns(shared_data):
    pts = fruitcloud.read_pcap(shared_data / GRAP)
    for k in KEYS:
        assert k in pts, k
        assert len(pts[k]) == len(pts["x"])
    assert pts["x"].dtype == np.float32
    assert set(np.unique(pts["laser_id"]).tolist()) <= set(range(16))
    assert pts["summary"]["points"] == len(pts["x"])


def test_read_pcap_equals_velodyne_decoder(shared_data):
    vd = pytest.importorskip("velodyne_decoder")
    path = shared_data / GRAP
    ours = fruitcloud.read_pcap(path)
    cfg = vd.Config(model=vd.Model.VLP16)
    scans = list(vd.read_pcap(str(path), cfg))
    # velodyne_decoder rows: x y z intensity time column ring return_type, time relative to the
    # scan's device stamp; its x = our Y, y = −X.
    ref = np.vstack([pts.astype(np.float64) for _, pts in scans])
    t_ref = np.concatenate([((st.device + pts[:, 4].astype(np.float64)) % 3600.0) * 1e6 for st, pts in scans])
    assert len(ref) == len(ours["x"])
    # velodyne_decoder's "ring" sorts the lasers by elevation; ours is the firing index.
    elevation = np.array([-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15])
    ring_of_laser = np.argsort(np.argsort(elevation))
    ours = dict(ours, ring=ring_of_laser[ours["laser_id"]])
    order_ours = np.lexsort((ours["ring"], np.round(ours["time_us"]).astype(np.int64)))
    order_ref = np.lexsort((ref[:, 6].astype(np.int64), np.round(t_ref).astype(np.int64)))
    o = {k: ours[k][order_ours] for k in KEYS + ["ring"]}
    r = ref[order_ref]
    assert np.abs(o["time_us"] - t_ref[order_ref]).max() <= 1.0
    assert np.array_equal(o["ring"].astype(np.int64), r[:, 6].astype(np.int64))
    assert np.array_equal(o["intensity"].astype(np.int64), r[:, 3].astype(np.int64))
    horiz = np.hypot(o["y"] - r[:, 0], -o["x"] - r[:, 1])
    assert horiz.max() <= 0.003
    assert np.abs(o["z"] - r[:, 2]).max() <= 0.003


def test_read_pcap_errors(tmp_path, shared_data):
    with pytest.raises(FileNotFoundError):
        fruitcloud.read_pcap(tmp_path / "missing.pcap")
    bad = tmp_path / "bad.pcap"
    bad.write_bytes(b"\x00\x01\x02\x03" * 10)
    with pytest.raises(fruitcloud.FormatError):
        fruitcloud.read_pcap(bad)
    with pytest.raises(ValueError):
        fruitcloud.read_pcap(shared_data / GRAP, model="not-a-model")
    with pytest.raises(TypeError):
        fruitcloud.read_pcap(shared_data / GRAP, bogus=1)


def test_read_pcap_frames_and_mcap(shared_data):
    some = fruitcloud.read_pcap(shared_data / GRAP, frames=(2, 5))
    assert set(np.unique(some["frame"]).tolist()) <= {2, 3, 4}
    m = fruitcloud.read_mcap(shared_data / "real/grap_mtls_sample.mcap")
    p = fruitcloud.read_pcap(shared_data / GRAP)
    assert len(m["x"]) == len(p["x"])
    assert np.array_equal(m["time_us"], p["time_us"])


def test_read_pcap_columns_are_moved_not_copied(shared_data):
    """Each column is the Rust Vec handed to numpy (the array does not own its data: its base is
    the Rust container), so the binding adds no per-point copy."""
    pts = fruitcloud.read_pcap(shared_data / GRAP)
    for k in KEYS:
        a = pts[k]
        assert a.base is not None and not a.flags.owndata, k
        assert a.flags.c_contiguous and a.ndim == 1, k
