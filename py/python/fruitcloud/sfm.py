"""The multi-view (P7) pipeline from photos: tiling → segmentation → stitching → projection onto
the structure-from-motion cloud → 3D detections, with a segmenter of your choice
(:mod:`fruitcloud.segment`). Tiling, stitching and the projection run in Rust; only the
segmenter runs in Python."""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, Mapping, Optional, Tuple, Union

import numpy as np

from . import _native

__all__ = ["segment_photo", "segment_photos", "detect", "write_masks", "read_masks"]


def _load_image(img: Union[np.ndarray, str, os.PathLike]) -> np.ndarray:
    if isinstance(img, np.ndarray):
        return img
    try:
        from PIL import Image
    except ImportError:
        raise ImportError("reading photos from files needs Pillow (pip install pillow); or pass arrays") from None
    with Image.open(img) as im:
        return np.asarray(im.convert("RGB"))


def segment_photo(image: np.ndarray, segmenter: Callable[[np.ndarray], Tuple[np.ndarray, Dict[int, float]]],
                  tiles: Optional[str] = "p7") -> Tuple[np.ndarray, Dict[int, float]]:
    """Segments one photo, tile by tile when ``tiles`` is ``"p7"``/``"p6"`` (or a JSON tiling
    config), and stitches the tiles back into photo coordinates. ``tiles=None`` segments the
    whole photo at once."""
    from .segment import check_output

    image = np.asarray(image)
    h, w = image.shape[:2]
    if tiles is None:
        return check_output(image, segmenter(image))
    grid = _native.tile_grid(w, h, tiles)
    outs = []
    for x0, y0, tw, th in grid:
        tile = np.ascontiguousarray(image[y0:y0 + th, x0:x0 + tw])
        outs.append(check_output(tile, segmenter(tile)))
    labels, scores = _native.stitch_tiles(grid, outs, w, h, tiles)
    return labels, dict(scores)


def _stem(name: Any) -> str:
    return os.path.splitext(os.path.basename(str(name)))[0]


def segment_photos(images: Mapping[str, Any], segmenter: Callable[[np.ndarray], Tuple[np.ndarray, Dict[int, float]]],
                   tiles: Optional[str] = "p7", progress: bool = False,
                   client: Any = None, batch_size: int = 8) -> Dict[str, Tuple[np.ndarray, Dict[int, float]]]:
    """Segments every photo (tiled and stitched as in :func:`segment_photo`) and returns
    ``{stem: (labels, scores)}`` in the order of ``images``.

    With a ``dask.distributed`` ``client`` the photos go to the cluster in batches of
    ``batch_size`` (:func:`fruitcloud.distributed.segment_batches`); the segmenter must then be
    picklable (the shipped ones are, the ONNX one by its model path). The result is the same as a
    local run."""
    items = list(images.items())
    if client is not None:
        from .distributed import segment_batches

        return segment_batches(items, segmenter, client=client, batch_size=batch_size, tiles=tiles)
    bar = None
    if progress:
        try:
            from tqdm import tqdm  # optional
            bar = tqdm(total=len(items), desc="segmenting", unit="photo")
        except ImportError:
            bar = None
    masks: Dict[str, Tuple[np.ndarray, Dict[int, float]]] = {}
    for name, img in items:
        masks[_stem(name)] = segment_photo(_load_image(img), segmenter, tiles)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return masks


def detect(images: Mapping[str, Any], cameras: Union[str, os.PathLike], cloud: Mapping[str, np.ndarray],
           segmenter: Callable[[np.ndarray], Tuple[np.ndarray, Dict[int, float]]], tiles: Optional[str] = "p7",
           config: Optional[Mapping[str, Any]] = None, fp_model: Optional[str] = "default",
           progress: bool = True, gt: Optional[Union[str, os.PathLike]] = None,
           client: Any = None, batch_size: int = 8, preset: Optional[str] = None) -> Dict[str, Any]:
    """Runs tiling → segmentation → stitching → projection (P7) on a photo set.

    ``images`` maps image stems (or names) to H×W×3 uint8 arrays or image paths; ``cameras`` is a
    COLMAP model directory, a Metashape XML or a Bundler .out; ``cloud`` a cloud dict (float64
    ``x, y, z``). ``gt`` (GRAP annotations) adds ``metrics`` to the summary, as ``fruitcloud
    project --gt`` does; ``preset``, ``config`` and ``fp_model`` as in :func:`fruitcloud.project`
    (default: the transfer preset with its view-share filter). With a Dask ``client`` the
    segmentation runs per photo batch on the cluster (:func:`segment_photos`); the projection
    runs here. Returns
    :func:`fruitcloud.project`'s result plus the photo masks (``write_masks`` saves them in the
    layout ``fruitcloud project --masks`` reads)."""
    from . import project as _project

    masks = segment_photos(images, segmenter, tiles=tiles, progress=progress, client=client, batch_size=batch_size)
    out = _project(cameras, masks, cloud, config=config, fp_model=fp_model, gt=gt, preset=preset)
    out["masks"] = masks
    return out


def write_masks(masks: Mapping[str, Tuple[np.ndarray, Mapping[int, float]]], directory: Union[str, os.PathLike]) -> list:
    """Writes ``{stem: (labels uint16 H×W, {id: score})}`` as ``DIR/STEM.png`` (8/16-bit label
    image) + ``DIR/STEM.json`` (scores): the mask directory ``fruitcloud project --masks DIR``
    reads. Returns the PNG paths."""
    os.makedirs(directory, exist_ok=True)
    paths = []
    for stem, (labels, scores) in masks.items():
        p = os.path.join(os.fspath(directory), f"{_stem(stem)}.png")
        _native.write_mask(p, np.ascontiguousarray(labels), {int(k): float(v) for k, v in scores.items()})
        paths.append(p)
    return paths


def read_masks(directory: Union[str, os.PathLike]) -> Dict[str, Tuple[np.ndarray, Dict[int, float]]]:
    """Reads a mask directory (``STEM.png`` + optional ``STEM.json``) into ``{stem: (labels, scores)}``."""
    out: Dict[str, Tuple[np.ndarray, Dict[int, float]]] = {}
    for name in sorted(os.listdir(directory)):
        if name.lower().endswith(".png"):
            labels, scores = _native.read_mask(os.path.join(os.fspath(directory), name))
            out[_stem(name)] = (labels, dict(scores))
    return out
