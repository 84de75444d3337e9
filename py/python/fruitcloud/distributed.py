"""Scale-out on Dask: run per-tree, per-pass or per-photo-batch work on a ``dask.distributed``
cluster (a ``LocalCluster`` by default; the same code runs on ``dask-jobqueue`` clusters), with
results identical to a local run and returned in input order.

Each task is a plain function of a file path (or a small picklable payload), so workers only
need the ``fruitcloud`` wheel and access to the files::

    from dask.distributed import Client
    from fruitcloud import distributed
    with Client() as client:                      # or Client(SLURMCluster(...))
        results = distributed.detect_trees(["Tree01.las", "Tree02.las"], client=client)

A whole orchard (``fruitcloud orchard`` on Dask, the same files byte for byte; see
docs/distributed.md)::

    python -m fruitcloud.distributed orchard orchard.toml -o OUT [--scheduler tcp://host:8786]
    distributed.orchard("orchard.toml", "OUT", client=client)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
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
    "orchard",
    "orchard_job",
    "main",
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


def orchard_job(manifest: str, out: str, job: Mapping[str, Any], force: bool = False) -> Dict[str, Any]:
    """One job of an orchard run on a worker (:func:`fruitcloud.orchard_run_job`): a row's steps
    into ``out/steps/<row>/`` (reused when complete); returns the job's record."""
    import fruitcloud

    return fruitcloud.orchard_run_job(manifest, out, job, force=force)


def orchard(manifest: os.PathLike | str, out: os.PathLike | str, client: Any = None, force: bool = False,
            n_workers: Optional[int] = None,
            on_done: Optional[Callable[[Dict[str, Any]], None]] = None) -> Dict[str, Any]:
    """``fruitcloud orchard MANIFEST -o OUT`` on a Dask cluster: plans the run locally (one job per
    row, :func:`fruitcloud.orchard_plan`), submits one task per job, gathers the records and
    runs the orchard step and the orchard's files on the client (:func:`fruitcloud.orchard_finish`).
    The Rust code is the CLI's, so ``out`` ends with the CLI's bytes (only ``run.json``'s
    ``seconds`` differ). Every worker must see the manifest, its inputs and ``out`` at the same
    absolute paths (a shared filesystem). ``client=None`` starts a LocalCluster of ``n_workers``
    processes for the call; any ``dask.distributed.Client`` (a scheduler address, a
    dask-jobqueue cluster) works. ``on_done(record)`` is called as each job finishes. Returns the
    summary dict of :func:`fruitcloud.orchard`."""
    import fruitcloud

    t0 = time.monotonic()
    jobs = fruitcloud.orchard_plan(manifest)
    if client is None:
        n = n_workers or max(1, min(len(jobs), os.cpu_count() or 1))
        with local_client(n_workers=n) as c:
            return _orchard_on(c, manifest, out, jobs, force, on_done, t0)
    return _orchard_on(client, manifest, out, jobs, force, on_done, t0)


def _orchard_on(client: Any, manifest: os.PathLike | str, out: os.PathLike | str, jobs: List[Dict[str, Any]],
                force: bool, on_done: Optional[Callable[[Dict[str, Any]], None]], t0: float) -> Dict[str, Any]:
    import fruitcloud
    from dask.distributed import as_completed

    # Workers may run in another folder: they get absolute paths; the summary keeps the caller's.
    m_abs, out_abs = os.path.abspath(os.fspath(manifest)), os.path.abspath(os.fspath(out))
    stamp = f"{os.getpid()}-{time.time_ns()}"
    futures = [client.submit(orchard_job, m_abs, out_abs, job, force, pure=False,
                             key=f"fruitcloud-orchard-{job['row']}-{stamp}")
               for job in jobs]
    if on_done is not None:
        for f in as_completed(futures):
            on_done(f.result())
    records = client.gather(futures)
    return fruitcloud.orchard_finish(manifest, out, records, force=force, elapsed_s=time.monotonic() - t0)


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m fruitcloud.distributed orchard MANIFEST.toml -o OUT [--scheduler ADDRESS]
    [--workers N] [--force] [--json]``."""
    p = argparse.ArgumentParser(
        prog="python -m fruitcloud.distributed",
        description="fruitcloud on a Dask cluster.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="""examples:
  python -m fruitcloud.distributed orchard O/orchard.toml -o R                 # LocalCluster
  python -m fruitcloud.distributed orchard O/orchard.toml -o R --workers 2 --json
  python -m fruitcloud.distributed orchard orchard.toml -o /shared/R --scheduler tcp://node1:8786

Writes the files of `fruitcloud orchard MANIFEST -o OUT`, byte for byte (run.json's times
aside). Workers must see the manifest, its inputs and OUT at the same paths (docs/distributed.md).""")
    sub = p.add_subparsers(dest="command", required=True)
    o = sub.add_parser("orchard", help="a whole orchard from one manifest, one Dask task per row",
                       description="fruitcloud orchard MANIFEST -o OUT with one Dask task per row "
                                   "(the same steps, step cache and files as the CLI).")
    o.add_argument("manifest", metavar="MANIFEST.toml", help="the orchard manifest")
    o.add_argument("-o", "--output", required=True, metavar="OUT", help="output folder (created)")
    o.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running dask.distributed scheduler (tcp://host:8786 or a scheduler file's "
                        "address); default: a LocalCluster on this machine")
    o.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: min(rows, CPUs)); not with --scheduler")
    o.add_argument("--force", action="store_true", help="redo every step")
    o.add_argument("--json", action="store_true", help="print the JSON summary on stdout")
    a = p.parse_args(argv)
    if a.workers is not None and (a.workers < 1 or a.scheduler):
        p.error("--workers takes a count of at least 1, and only without --scheduler")

    def done(rec: Dict[str, Any]) -> None:
        ran = sum(1 for s in rec["steps"] if not s["reused"])
        _say(f"{rec['row']:>10} done: {ran} steps run, {len(rec['steps']) - ran} reused")

    try:
        try:
            from dask.distributed import Client
        except ImportError:
            raise RuntimeError("fruitcloud.distributed needs dask[distributed] (pip install dask[distributed])") from None
        if a.scheduler:
            with Client(a.scheduler) as client:
                s = orchard(a.manifest, a.output, client=client, force=a.force, on_done=done)
        else:
            s = orchard(a.manifest, a.output, force=a.force, n_workers=a.workers, on_done=done)
    except Exception as e:  # noqa: BLE001 — every failure is a message and exit code 1
        _say(f"error: {e}")
        return 1
    for st in s["steps"]:
        _say(f"{st['row']:>10} {st['step']:<8} {'reused' if st['reused'] else 'ran   '} {st['seconds']:.2f} s")
    cc = s.get("mass_kg_count_corrected")
    _say(f"{s['name']}: {s['rows']} rows, {s['trees']} trees, {s['detections']} fruit detected, "
         f"{s['mass_kg_detected']:.2f} kg detected" + (f", {cc:.2f} kg count-corrected" if cc is not None else "")
         + f"; {s['steps_run']} steps run, {s['steps_reused']} reused; {s['seconds']:.1f} s")
    for n in s["notes"]:
        _say(f"note: {n}")
    _say(f"wrote {', '.join(s['files'])} in {a.output}")
    if a.json:
        print(json.dumps(s, indent=2))
    return 0


if __name__ == "__main__":
    # Run through the imported module, so the tasks pickle as fruitcloud.distributed.* (workers
    # import it) rather than as functions of __main__.
    from fruitcloud import distributed as _distributed

    sys.exit(_distributed.main())
