"""Scale-out on Dask: run per-tree, per-pass or per-photo-batch work on a ``dask.distributed``
cluster (a ``LocalCluster`` by default; the same code runs on ``dask-jobqueue`` clusters), with
results identical to a local run and returned in input order.

Each task is a plain function of a file path (or a small picklable payload), so workers only
need the ``fruitcloud`` wheel and access to the files::

    from dask.distributed import Client
    from fruitcloud import distributed
    with Client() as client:                      # or Client(SLURMCluster(...))
        results = distributed.detect_trees(["Tree01.las", "Tree02.las"], client=client)
"""

from __future__ import annotations

import contextlib
import os
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple

__all__ = [
    "local_client",
    "map_tasks",
    "detect_trees",
    "detect_tree",
    "georeference_pass",
    "georeference_passes",
    "segment_batch",
    "segment_batches",
    "summarise",
]


@contextlib.contextmanager
def local_client(n_workers: Optional[int] = None, threads_per_worker: int = 1, processes: bool = True) -> Iterator[Any]:
    """A ``dask.distributed.Client`` on a fresh ``LocalCluster``, closed on exit."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ImportError("fruitcloud.distributed needs dask[distributed] (pip install fruitcloud[dask])") from None
    n = n_workers or max(1, min(4, os.cpu_count() or 1))
    with LocalCluster(n_workers=n, threads_per_worker=threads_per_worker, processes=processes,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


def map_tasks(fn: Callable[..., Any], items: Sequence[Any], client: Any = None, **kwargs: Any) -> List[Any]:
    """Runs ``fn(item, **kwargs)`` for every item on the cluster and gathers the results in input
    order. With ``client=None`` a LocalCluster is started for the call."""
    items = list(items)
    if client is None:
        with local_client(n_workers=min(len(items), os.cpu_count() or 1) or 1) as c:
            return map_tasks(fn, items, client=c, **kwargs)
    futures = client.map(fn, items, pure=False, **kwargs)
    return client.gather(futures)


def detect_tree(path: str, config: Optional[Mapping[str, Any]] = None, model: Optional[str] = None) -> Dict[str, Any]:
    """Reads one tree's cloud and runs :func:`fruitcloud.detect` on it (the task run on a worker).
    Returns the detections and the summary (not the cloud, to keep transfers small)."""
    import fruitcloud

    cloud = fruitcloud.read_cloud(path)
    out = fruitcloud.detect(cloud, config=config, model=model)
    return {"path": os.fspath(path), "detections": out["detections"], "summary": out["summary"]}


def detect_trees(paths: Sequence[os.PathLike | str], config: Optional[Mapping[str, Any]] = None,
                 model: Optional[os.PathLike | str] = None, client: Any = None) -> List[Dict[str, Any]]:
    """Detects fruit in each tree cloud on the cluster; results in the order of ``paths``."""
    model_s = None if model is None else os.fspath(model)
    cfg = None if config is None else dict(config)
    return map_tasks(detect_tree, [os.fspath(p) for p in paths], client=client, config=cfg, model=model_s)


def georeference_pass(lidar: str, gnss: str, config: Optional[Mapping[str, Any]] = None,
                      preset: Optional[str] = None, decode: Optional[Mapping[str, Any]] = None,
                      detect: Optional[Mapping[str, Any]] = None, model: Optional[str] = None,
                      return_cloud: bool = True) -> Dict[str, Any]:
    """One pass (a Velodyne capture and its GNSS track) on a worker: decode + georeference
    (:func:`fruitcloud.georeference`) and, when ``detect`` is given (a ``DetectConfig`` override
    dict, ``{}`` for the defaults), the LiDAR detection pipeline on the georeferenced cloud.
    Returns ``{"lidar", "gnss", "summary", "cloud" (unless return_cloud=False), "detections",
    "detect_summary"}``."""
    import fruitcloud

    cloud = fruitcloud.georeference(lidar, gnss, config=config, preset=preset, decode=decode)
    summary = cloud.pop("summary")
    out: Dict[str, Any] = {"lidar": os.fspath(lidar), "gnss": os.fspath(gnss), "summary": summary}
    if detect is not None:
        det = fruitcloud.detect(cloud, config=detect, model=model)
        out["detections"] = det["detections"]
        out["detect_summary"] = det["summary"]
    if return_cloud:
        out["cloud"] = cloud
    return out


def georeference_passes(passes: Sequence[Tuple[os.PathLike | str, os.PathLike | str]],
                        config: Optional[Mapping[str, Any]] = None, preset: Optional[str] = None,
                        decode: Optional[Mapping[str, Any]] = None, detect: Optional[Mapping[str, Any]] = None,
                        model: Optional[os.PathLike | str] = None, return_cloud: bool = True,
                        client: Any = None) -> List[Dict[str, Any]]:
    """Georeferences (and optionally detects in) each pass ``(lidar, gnss)`` on the cluster, one
    task per pass; results in the order of ``passes``. Pass ``config={"pass_id": ...}``-style
    overrides per pass by calling :func:`georeference_pass` through :func:`map_tasks` yourself."""
    items = [(os.fspath(a), os.fspath(b)) for a, b in passes]
    return map_tasks(_georeference_item, items, client=client, config=None if config is None else dict(config),
                     preset=preset, decode=None if decode is None else dict(decode),
                     detect=None if detect is None else dict(detect),
                     model=None if model is None else os.fspath(model), return_cloud=return_cloud)


def _georeference_item(item: Tuple[str, str], **kwargs: Any) -> Dict[str, Any]:
    return georeference_pass(item[0], item[1], **kwargs)


def segment_batch(batch: Sequence[Tuple[str, Any]], segmenter: Callable[[Any], Any],
                  tiles: Optional[str] = "p7") -> List[Tuple[str, Any]]:
    """Segments a batch of ``(name, image array or path)`` photos on a worker (tiling and
    stitching as :func:`fruitcloud.sfm.segment_photo`); returns ``[(stem, (labels, scores))]``."""
    from . import sfm

    return [(sfm._stem(name), sfm.segment_photo(sfm._load_image(img), segmenter, tiles)) for name, img in batch]


def segment_batches(images: Sequence[Tuple[str, Any]], segmenter: Callable[[Any], Any], client: Any = None,
                    batch_size: int = 8, tiles: Optional[str] = "p7") -> Dict[str, Any]:
    """Segments photos on the cluster, ``batch_size`` photos per task (the segmenter is shipped
    once per task); returns ``{stem: (labels, scores)}`` in input order, equal to a local run."""
    if batch_size < 1:
        raise ValueError(f"batch_size must be at least 1, got {batch_size}")
    items = list(images.items()) if isinstance(images, Mapping) else list(images)
    batches = [items[i:i + batch_size] for i in range(0, len(items), batch_size)]
    if client is not None:
        seg = client.scatter(segmenter, broadcast=True)
        parts = map_tasks(segment_batch, batches, client=client, segmenter=seg, tiles=tiles)
    else:
        parts = map_tasks(segment_batch, batches, client=None, segmenter=segmenter, tiles=tiles)
    out: Dict[str, Any] = {}
    for part in parts:
        for stem, m in part:
            out[stem] = m
    return out


def summarise(results: Sequence[Mapping[str, Any]]) -> List[Dict[str, Any]]:
    """Per-tree counts from :func:`detect_trees` results: ``[{"path", "detections"}]``."""
    return [{"path": r["path"], "detections": len(r["detections"])} for r in results]
