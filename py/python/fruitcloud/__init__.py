"""fruitcloud — finds fruit in 3D.

Velodyne captures (pcap/MCAP) + RTK-GNSS, RGB-D captures and photo sets reconstructed by
structure-from-motion → georeferenced fruit detections, counts per tree, yield and canopy
geometry. The engine is Rust (``fruitcloud._native``); this package re-exports it with numpy
arrays in and out. Every default lives in the Rust configs: a keyword left out (or ``None``)
takes the Rust default, and ``default_config(stage)`` (or ``fruitcloud params`` on the command
line) shows them.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native
from ._native import (
    FormatError,
    dbscan,
    kmeans,
    read_cameras,
    read_cloud,
    read_mask,
    statistical_outlier_removal,
    version,
    write_cloud,
    write_mask,
)

__all__ = [
    "FormatError",
    "read_cloud",
    "write_cloud",
    "statistical_outlier_removal",
    "dbscan",
    "kmeans",
    "read_pcap",
    "read_mcap",
    "georeference",
    "project",
    "detect",
    "evaluate",
    "default_config",
    "simulate",
    "orchard",
    "orchard_plan",
    "orchard_run_job",
    "orchard_finish",
    "read_mask",
    "read_cameras",
    "write_mask",
    "version",
]
__version__ = version()

PathLike = Union[str, "os.PathLike[str]"]


def default_config(stage: str) -> Dict[str, Any]:
    """The default configuration of a stage (``decode``, ``georef``, ``project``, ``detect``,
    ``eval``, ``sor``, ``dbscan``, ``simulate``) as a dict."""
    return json.loads(_native.default_config(stage))


def _config_json(config: Optional[Mapping[str, Any]]) -> Optional[str]:
    if config is None:
        return None
    if not isinstance(config, Mapping):
        raise ValueError(f"config must be a mapping (dict), got {type(config).__name__}")
    return json.dumps(config)


def _decode(path: PathLike, overrides: Dict[str, Any]) -> Dict[str, np.ndarray]:
    cols, summary = _native.decode_capture(os.fspath(path), json.dumps(overrides))
    cols = dict(cols)
    cols["summary"] = json.loads(summary)
    return cols


def _frames(frames: Any) -> Optional[list]:
    if frames is None:
        return None
    if isinstance(frames, range):
        if frames.step != 1:
            raise ValueError("frames must be a contiguous range")
        return [frames.start, frames.stop]
    try:
        a, b = frames
    except (TypeError, ValueError):
        raise ValueError(f"frames must be (first, end) — half-open — or a range, got {frames!r}") from None
    return [int(a), int(b)]


def read_pcap(
    path: PathLike,
    model: Optional[str] = None,
    return_mode: Optional[str] = None,
    vertical_correction: bool = True,
    frames: Any = None,
) -> Dict[str, np.ndarray]:
    """Decodes a Velodyne pcap/pcapng capture into numpy columns.

    Keys are the ``fruitcloud decode`` CSV columns: ``x, y, z`` (float32, sensor frame, VeloView
    axes X = r cos ω sin α, Y = r cos ω cos α, Z = r sin ω; velodyne_decoder's are x = Y, y = −X),
    ``intensity`` (uint8 calibrated reflectivity), ``laser_id``, ``azimuth_deg``, ``distance_m``,
    ``time_us`` (µs past the top of the UTC hour), ``return_type`` (1 strongest, 2 last, 3 both),
    ``frame``; plus ``summary`` (the decode summary dict). ``model`` (``vlp16``, ``vlp16-hires``,
    ``hdl32``, ``vlp32c``, ``vlp32a``, ``vlp32b``, ``vls128``, ``hdl64e-s1``, ``hdl64e-s2``,
    ``hdl64e-s3``) overrides the product byte (the HDL-64E also needs a calibration file, which
    this function does not take yet: use ``fruitcloud decode --calibration``);
    ``frames=(first, end)`` keeps a half-open range of rotations.
    """
    overrides: Dict[str, Any] = {"vertical_correction": bool(vertical_correction)}
    if model is not None:
        overrides["model"] = model
    if return_mode is not None:
        overrides["return_mode"] = return_mode
    if frames is not None:
        overrides["frames"] = _frames(frames)
    return _decode(path, overrides)


def read_mcap(
    path: PathLike,
    topic: Optional[str] = None,
    model: Optional[str] = None,
    return_mode: Optional[str] = None,
    vertical_correction: bool = True,
    frames: Any = None,
) -> Dict[str, np.ndarray]:
    """Decodes the ``velodyne_msgs/msg/VelodyneScan`` messages of a ROS 2 MCAP recording on
    ``topic`` (default from the Rust config: ``/velodyne_packets``); same columns as
    :func:`read_pcap`."""
    overrides: Dict[str, Any] = {"vertical_correction": bool(vertical_correction)}
    if topic is not None:
        overrides["mcap_topic"] = topic
    if model is not None:
        overrides["model"] = model
    if return_mode is not None:
        overrides["return_mode"] = return_mode
    if frames is not None:
        overrides["frames"] = _frames(frames)
    return _decode(path, overrides)


def georeference(
    lidar: PathLike,
    gnss: PathLike,
    config: Optional[Mapping[str, Any]] = None,
    preset: Optional[str] = None,
    lever_arm: Optional[Sequence[float]] = None,
    decode: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """Georeferences a Velodyne capture with an RTK-GNSS track (METHODS §1.2).

    ``preset`` (e.g. ``"grap-mtls"``) starts from a named preset; ``config`` overrides fields of
    the Rust ``GeorefConfig`` (nested dicts); ``lever_arm`` is τ (sensor → antenna) [m];
    ``decode`` overrides the decoder config. Returns the cloud dict (float64 UTM ``x``=E,
    ``y``=N, ``z``=h, reflectance, laser id, time, ...) with ``summary`` (time overlap, travel
    direction and speed, yaw/pitch, points per filter, bounding box).
    """
    cfg = dict(config or {})
    if lever_arm is not None:
        la = [float(v) for v in lever_arm]
        if len(la) != 3:
            raise ValueError(f"lever_arm must have 3 values (x, y, z), got {lever_arm!r}")
        cfg["lever_arm_m"] = la
    cloud, summary = _native.georeference_capture(
        os.fspath(lidar), os.fspath(gnss), json.dumps(cfg) if cfg else None, preset, _config_json(decode)
    )
    cloud = dict(cloud)
    cloud["summary"] = json.loads(summary)
    return cloud


def detect(
    cloud: Mapping[str, np.ndarray],
    config: Optional[Mapping[str, Any]] = None,
    model: Optional[PathLike] = None,
    preset: Optional[str] = None,
) -> Dict[str, Any]:
    """Runs the LiDAR fruit-detection pipeline on a cloud dict.

    ``cloud`` has float64 ``x``, ``y``, ``z`` and float32 ``reflectance`` [%] (as returned by
    :func:`read_cloud`). ``preset`` is ``"transfer"`` (the default: adaptive reflectance
    threshold, M1, cap merge, shape rules), ``"p4"`` (the paper) or ``"p5"`` (SVMs; needs
    ``model``); ``config`` overrides fields of it (nested dicts, unknown keys are errors);
    ``model`` is a models JSON written by ``fruitcloud train``. ``summary["warnings"]`` says
    what looked wrong and what to do.

    Returns ``{"detections": [...], "cluster_id": int32 array, "summary": {...}, "cloud": cloud}``.
    """
    dets, cluster_ids, summary = _native.detect_cloud(
        dict(cloud),
        _config_json(config),
        None if model is None else os.fspath(model),
        preset,
    )
    return {
        "detections": json.loads(dets)["detections"],
        "cluster_id": cluster_ids,
        "summary": json.loads(summary),
        "cloud": cloud,
    }


def evaluate(
    detections: Union[Mapping[str, Any], list],
    gt: PathLike,
    cloud: Optional[Mapping[str, np.ndarray]] = None,
    config: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """Evaluates detections against GRAP ground-truth annotations (a directory of TXT files).

    ``detections`` is the result of :func:`detect` (which carries its cloud) or a list of
    detection dicts with ``point_indices`` into ``cloud``. Returns the evaluation dict:
    ``metrics`` (``dr, recall, precision, fpr, mdr, f1, tp, fp, md, detections, fruits`` and the
    P4 keys ``success_l, fdr_l, success_id, fdr_id``), counts and the per-detection/per-fruit
    matching.
    """
    if isinstance(detections, Mapping):
        if cloud is None:
            cloud = detections.get("cloud")
        dets = detections["detections"]
    else:
        dets = list(detections)
    if cloud is None:
        raise ValueError("evaluate needs the cloud the detections refer to (pass cloud=...)")
    out = _native.evaluate_detections(
        dict(cloud), json.dumps({"detections": dets}), os.fspath(gt), _config_json(config)
    )
    return json.loads(out)


def project(
    cameras: PathLike,
    masks: Union[PathLike, Mapping[str, Any]],
    cloud: Mapping[str, np.ndarray],
    score_min: Optional[float] = None,
    association: Optional[str] = None,
    fp_model: Optional[str] = "default",
    config: Optional[Mapping[str, Any]] = None,
    gt: Optional[PathLike] = None,
    eval_config: Optional[Mapping[str, Any]] = None,
    preset: Optional[str] = None,
) -> Dict[str, Any]:
    """Projects 2D instance masks from many photos onto a cloud (P7, METHODS §4).

    ``cameras``: a COLMAP model directory, a Metashape/PhotoScan XML or a Bundler .out.
    ``masks``: a directory of 8/16-bit label PNGs named after the photos (with optional
    ``STEM.json`` score sidecars), a COCO or VIA file, or a dict ``{stem: (labels uint16 H×W,
    {id: score})}``. ``score_min`` (paper 0.5, reference code 0.95) and ``association``
    (``"iou"`` paper, ``"either"`` reference code) override the preset's settings, as does
    ``config``; ``preset`` is ``"transfer"`` (the default, as ``fruitcloud project``), ``"paper"``
    or ``"reference"``. ``fp_model`` is ``"default"`` (the preset's own: the view-share filter
    with transfer, the published 6-feature SVM with paper and reference), ``"view-share"``,
    ``"published"``, ``None``/``"none"`` or a model JSON path (``fruitcloud train --sfm``). ``gt`` (a GRAP annotation directory or file) adds ``metrics`` to the summary, as
    ``fruitcloud project --gt`` does (``eval_config`` overrides the Rust ``EvalConfig``). Returns
    ``{"detections", "summary", "point_score", "point_detections", "cloud"}``.
    """
    cfg = dict(config or {})
    if score_min is not None:
        cfg["score_min"] = float(score_min)
    if association is not None:
        cfg["association"] = association
    fp = "none" if fp_model is None else os.fspath(fp_model)
    if isinstance(masks, Mapping):
        dets, summary, score, count = _native.project_masks(
            os.fspath(cameras), dict(cloud), None, dict(masks), json.dumps(cfg) if cfg else None, fp, preset)
    else:
        dets, summary, score, count = _native.project_masks(
            os.fspath(cameras), dict(cloud), os.fspath(masks), None, json.dumps(cfg) if cfg else None, fp, preset)
    out = {"detections": json.loads(dets)["detections"], "summary": json.loads(summary),
           "point_score": score, "point_detections": count, "cloud": cloud}
    if gt is not None:
        ev = evaluate(out["detections"], gt, cloud=cloud, config=eval_config)
        out["summary"]["metrics"] = ev["metrics"]
        if ev.get("field") is not None:
            out["summary"]["field_metrics"] = ev["field"]
    return out


def simulate(
    out: PathLike,
    trees: Optional[int] = None,
    seed: Optional[int] = None,
    passes: Union[str, Sequence[str]] = "h1-e,h1-w",
    config: Optional[Mapping[str, Any]] = None,
    pcap: bool = True,
    mcap: bool = True,
    truth_cloud: bool = True,
) -> Dict[str, Any]:
    """Simulates an orchard row scanned by a virtual MTLS, as ``fruitcloud simulate`` does, and
    writes the real formats under ``out``: ``lidar/PASS.pcap`` (and ``.mcap``), ``gnss/PASS.txt``
    (GRAP TXT, UTM zone of the scene) and ``.nmea``, ``gt/annotations/TreeNN/*.txt``,
    ``gt/field_counts.csv``, ``truth/...`` and ``scene.json``.

    ``trees`` and ``seed`` override the Rust ``SimConfig`` (``default_config("simulate")``), as
    does ``config`` (nested dicts, unknown keys are errors); ``passes`` is a comma-separated list
    or a sequence of ``h1-e, h1-w, h2-e, h2-w`` (optionally ``-af``). Same seed → identical bytes.
    Returns the summary dict (files written, fruits per tree, points per pass).
    """
    cfg: Dict[str, Any] = dict(config or {})
    if trees is not None:
        if int(trees) < 1:
            raise ValueError(f"trees must be at least 1, got {trees}")
        scene = dict(cfg.get("scene", {}))
        scene["trees"] = int(trees)
        cfg["scene"] = scene
    if seed is not None:
        cfg["seed"] = int(seed)
    if not isinstance(passes, str):
        passes = ",".join(passes)
    summary = _native.simulate(os.fspath(out), json.dumps(cfg) if cfg else None, passes,
                               bool(pcap), bool(mcap), bool(truth_cloud))
    return json.loads(summary)


def orchard(manifest: PathLike, out: PathLike, force: bool = False, threads: Optional[int] = None) -> Dict[str, Any]:
    """Runs a whole orchard as ``fruitcloud orchard MANIFEST -o OUT --json`` does (the same Rust
    code, the same bytes in ``out``): every row's steps (reused when unchanged, all redone with
    ``force``), the orchard's yield model, ``trees.csv``, ``orchard.gpkg``, the GeoJSON files,
    ``report.html`` and ``run.json``. Returns the summary dict (``steps_run``, ``steps_reused``,
    ``steps``, ``detections``, ``mass_kg_detected``, …). ``threads``: size of the thread pool
    (results never depend on it)."""
    return json.loads(_native.orchard(os.fspath(manifest), os.fspath(out), bool(force), threads))


def orchard_plan(manifest: PathLike) -> list:
    """The independent jobs of an orchard run, one per row: ``[{"row", "steps"}]`` (what
    :func:`fruitcloud.distributed.orchard` submits as Dask tasks)."""
    return json.loads(_native.orchard_plan(os.fspath(manifest)))


def orchard_run_job(manifest: PathLike, out: PathLike, job: Mapping[str, Any], force: bool = False) -> Dict[str, Any]:
    """Runs one job of :func:`orchard_plan` into ``out`` (its row's steps through the step
    cache of ``out/steps``); returns its record ``{"row", "steps": [{"row", "step", "key",
    "reused", "seconds"}]}`` for :func:`orchard_finish`."""
    return json.loads(_native.orchard_run_job(os.fspath(manifest), os.fspath(out), json.dumps(dict(job)),
                                              bool(force)))


def orchard_finish(manifest: PathLike, out: PathLike, records: Sequence[Mapping[str, Any]], force: bool = False,
                   elapsed_s: Optional[float] = None) -> Dict[str, Any]:
    """The orchard step over the records of every row's job (any order) and the orchard's files in
    ``out``; returns the summary of :func:`orchard` (``seconds`` counted from ``elapsed_s`` ago)."""
    return json.loads(_native.orchard_finish(os.fspath(manifest), os.fspath(out),
                                             json.dumps([dict(r) for r in records]), bool(force), elapsed_s))
