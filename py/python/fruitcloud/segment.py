"""Instance segmenters for the multi-view pipeline (P7).

A segmenter is any callable ``segmenter(image) -> (labels, scores)`` taking an ``H×W×3`` uint8
RGB image and returning an ``H×W`` uint16 instance label image (0 = background, 1..n the
instances) and a ``{id: score}`` dict. :class:`Segmenter` is the protocol; this module ships three:

- :class:`ColorThresholdSegmenter` — a classical baseline (red-fruit colour rule + connected
  components), no model needed;
- :class:`OnnxInstanceSegmenter` — any Mask R-CNN-style ONNX model (outputs ``boxes``,
  ``labels``, ``scores``, ``masks``), run by ONNX Runtime on the CPU (``pip install
  fruitcloud[onnx]``);
- :class:`TorchvisionMaskRCNN` — torchvision's Mask R-CNN from a local checkpoint (optional
  extra ``fruitcloud[torch]``; never downloads weights).
"""

from __future__ import annotations

import os
from typing import Dict, Optional, Protocol, Sequence, Tuple, runtime_checkable

import numpy as np

__all__ = [
    "Segmenter",
    "ColorThresholdSegmenter",
    "OnnxInstanceSegmenter",
    "TorchvisionMaskRCNN",
    "masks_to_labels",
    "check_output",
]

LabelsAndScores = Tuple[np.ndarray, Dict[int, float]]


@runtime_checkable
class Segmenter(Protocol):
    """``segmenter(image HxWx3 uint8) -> (label image HxW uint16, {id: score})``."""

    def __call__(self, image: np.ndarray) -> LabelsAndScores: ...


def _check_image(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be an H×W×3 uint8 array, got shape {image.shape} dtype {image.dtype}")
    return image


def check_output(image: np.ndarray, out: LabelsAndScores) -> LabelsAndScores:
    """Validates a segmenter's output against the protocol (shape, dtype, ids with scores)."""
    labels, scores = out
    labels = np.asarray(labels)
    if labels.shape != image.shape[:2]:
        raise ValueError(f"label image has shape {labels.shape}, expected {image.shape[:2]}")
    if labels.dtype != np.uint16:
        raise ValueError(f"label image must be uint16, got {labels.dtype}")
    ids = set(np.unique(labels).tolist()) - {0}
    missing = ids - set(int(k) for k in scores)
    if missing:
        raise ValueError(f"instances {sorted(missing)} have no score")
    return labels, {int(k): float(v) for k, v in scores.items()}


def masks_to_labels(
    masks: np.ndarray, scores: Sequence[float], threshold: float = 0.5, score_min: float = 0.0
) -> LabelsAndScores:
    """Soft or binary masks ``(n, H, W)`` → a uint16 label image and scores. Instances are
    painted in ascending score order, so where masks overlap the higher score wins; ids are
    1..n in descending score order."""
    masks = np.asarray(masks)
    if masks.ndim == 4:
        masks = masks[:, 0]
    if masks.ndim != 3:
        raise ValueError(f"masks must be (n, H, W) or (n, 1, H, W), got {masks.shape}")
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    if len(scores) != len(masks):
        raise ValueError(f"{len(masks)} masks but {len(scores)} scores")
    keep = np.nonzero(scores >= score_min)[0]
    order = keep[np.argsort(-scores[keep], kind="stable")]
    labels = np.zeros(masks.shape[1:], np.uint16)
    out_scores: Dict[int, float] = {}
    for rank in range(len(order) - 1, -1, -1):
        i = order[rank]
        m = masks[i] > threshold
        if m.any():
            labels[m] = rank + 1
    present = set(np.unique(labels).tolist()) - {0}
    for rank, i in enumerate(order):
        if rank + 1 in present:
            out_scores[rank + 1] = float(scores[i])
    return labels, out_scores


def _components(mask: np.ndarray) -> Tuple[np.ndarray, int]:
    try:
        from scipy import ndimage
    except ImportError:  # pragma: no cover - scipy is a test dependency
        raise ImportError("ColorThresholdSegmenter needs scipy (pip install scipy)") from None
    lab, n = ndimage.label(mask, structure=np.ones((3, 3), bool))
    return lab, n


class ColorThresholdSegmenter:
    """A classical baseline for red fruit: a pixel is fruit when ``R ≥ min_red`` and
    ``R ≥ ratio·G`` and ``R ≥ ratio·B``; 8-connected components of at least ``min_area`` pixels
    are the instances, scored by their mean redness margin mapped to 0..1."""

    def __init__(self, min_red: int = 90, ratio: float = 1.4, min_area: int = 30):
        if min_area < 1:
            raise ValueError("min_area must be ≥ 1")
        self.min_red = int(min_red)
        self.ratio = float(ratio)
        self.min_area = int(min_area)

    def __call__(self, image: np.ndarray) -> LabelsAndScores:
        image = _check_image(image)
        rgb = image.astype(np.float32)
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        fruit = (r >= self.min_red) & (r >= self.ratio * g) & (r >= self.ratio * b)
        lab, n = _components(fruit)
        labels = np.zeros(image.shape[:2], np.uint16)
        scores: Dict[int, float] = {}
        if n == 0:
            return labels, scores
        areas = np.bincount(lab.ravel(), minlength=n + 1)
        margin = (r - np.maximum(g, b)) / 255.0
        sums = np.bincount(lab.ravel(), weights=margin.ravel(), minlength=n + 1)
        next_id = 1
        for c in range(1, n + 1):
            if areas[c] < self.min_area:
                continue
            labels[lab == c] = next_id
            scores[next_id] = float(np.clip(0.5 + sums[c] / areas[c], 0.0, 1.0))
            next_id += 1
        return labels, scores


class OnnxInstanceSegmenter:
    """Runs a Mask R-CNN-style instance-segmentation ONNX model with ONNX Runtime (CPU).

    The model takes one float32 image, ``3×H×W`` (or ``1×3×H×W``) in 0..1 (``scale=1/255``) —
    the torchvision export convention — and returns ``boxes (n,4)``, ``labels (n,)``,
    ``scores (n,)`` and ``masks (n,1,H,W)`` (soft, thresholded at ``mask_threshold``). Output
    names are looked up as given, else by shape. ``class_ids`` keeps only those classes."""

    def __init__(
        self,
        model_path: os.PathLike | str,
        score_min: float = 0.5,
        mask_threshold: float = 0.5,
        class_ids: Optional[Sequence[int]] = None,
        scale: float = 1.0 / 255.0,
        providers: Optional[Sequence[str]] = None,
        output_names: Optional[Dict[str, str]] = None,
    ):
        try:
            import onnxruntime as ort
        except ImportError:
            raise ImportError("OnnxInstanceSegmenter needs onnxruntime (pip install fruitcloud[onnx])") from None
        if not os.path.exists(model_path):
            raise FileNotFoundError(f"ONNX model not found: {model_path}")
        # Picklable by its arguments (an InferenceSession is not): Dask workers rebuild it.
        self._args = (os.fspath(model_path), score_min, mask_threshold,
                      None if class_ids is None else list(class_ids), scale,
                      None if providers is None else list(providers),
                      None if output_names is None else dict(output_names))
        self.session = ort.InferenceSession(os.fspath(model_path), providers=list(providers or ["CPUExecutionProvider"]))
        inp = self.session.get_inputs()
        if len(inp) != 1:
            raise ValueError(f"{model_path}: expected a model with one image input, found {len(inp)}")
        self.input_name = inp[0].name
        self.input_rank = len(inp[0].shape)
        self.score_min = float(score_min)
        self.mask_threshold = float(mask_threshold)
        self.class_ids = None if class_ids is None else set(int(c) for c in class_ids)
        self.scale = float(scale)
        names = [o.name for o in self.session.get_outputs()]
        wanted = {"boxes": "boxes", "labels": "labels", "scores": "scores", "masks": "masks"}
        wanted.update(output_names or {})
        missing = [v for v in ("scores", "masks") if wanted[v] not in names]
        if missing:
            raise ValueError(f"{model_path}: outputs {missing} not found among {names} (pass output_names=...)")
        self.names = wanted
        self.has_labels = wanted["labels"] in names

    def __reduce__(self):
        return (OnnxInstanceSegmenter, self._args)

    def __call__(self, image: np.ndarray) -> LabelsAndScores:
        image = _check_image(image)
        x = image.transpose(2, 0, 1).astype(np.float32) * self.scale
        if self.input_rank == 4:
            x = x[None]
        fetch = [self.names["scores"], self.names["masks"]] + ([self.names["labels"]] if self.has_labels else [])
        outs = self.session.run(fetch, {self.input_name: x})
        scores, masks = np.asarray(outs[0]).reshape(-1), np.asarray(outs[1])
        if self.has_labels and self.class_ids is not None:
            keep = np.isin(np.asarray(outs[2]).reshape(-1), list(self.class_ids))
            scores, masks = scores[keep], masks[keep]
        if masks.ndim == 4:
            masks = masks[:, 0]
        if masks.shape[1:] != image.shape[:2]:
            raise ValueError(f"model masks have size {masks.shape[1:]}, image is {image.shape[:2]}")
        return masks_to_labels(masks, scores, self.mask_threshold, self.score_min)


class TorchvisionMaskRCNN:
    """torchvision's ``maskrcnn_resnet50_fpn`` loaded from a LOCAL checkpoint (a ``state_dict``
    file); never downloads weights. ``num_classes`` must match the checkpoint (2 = background +
    apple for a fruit model)."""

    def __init__(self, checkpoint: os.PathLike | str, num_classes: int = 2, score_min: float = 0.5,
                 mask_threshold: float = 0.5, device: str = "cpu"):
        try:
            import torch
            from torchvision.models.detection import maskrcnn_resnet50_fpn
        except ImportError:
            raise ImportError("TorchvisionMaskRCNN needs torch and torchvision (pip install fruitcloud[torch])") from None
        if not os.path.exists(checkpoint):
            raise FileNotFoundError(f"checkpoint not found: {checkpoint}")
        model = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=num_classes)
        state = torch.load(os.fspath(checkpoint), map_location=device)
        model.load_state_dict(state.get("model", state) if isinstance(state, dict) else state)
        self.model = model.eval().to(device)
        self.torch = torch
        self.device = device
        self.score_min = float(score_min)
        self.mask_threshold = float(mask_threshold)

    def __call__(self, image: np.ndarray) -> LabelsAndScores:
        image = _check_image(image)
        x = self.torch.from_numpy(image.transpose(2, 0, 1).astype(np.float32) / 255.0).to(self.device)
        with self.torch.no_grad():
            out = self.model([x])[0]
        masks = out["masks"].cpu().numpy()
        scores = out["scores"].cpu().numpy()
        return masks_to_labels(masks, scores, self.mask_threshold, self.score_min)
