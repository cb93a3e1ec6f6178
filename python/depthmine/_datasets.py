"""Map-style datasets of a mined YouTube3D-format folder and of a DIW CSV."""

from __future__ import annotations

import json
import os
from typing import Any, Callable, List, Optional, Sequence, Tuple

import numpy as np

from . import _native

try:  # A torch Dataset when torch is there, so DataLoader and its samplers accept it.
    from torch.utils.data import Dataset as _Base
except ImportError:  # pragma: no cover - exercised where torch is absent
    _Base = object  # type: ignore[assignment,misc]

Sample = Tuple[np.ndarray, np.ndarray]


def read_annotation(path: "os.PathLike[str] | str") -> np.ndarray:
    """A 5×N float32 annotation (``.npy``): rows y_A, x_A, y_B, x_B in [0, 1] and r
    (+1 when A is farther). Sizes in the header are checked against the file."""
    shape, data = _native.read_npy_f32(os.fspath(path))
    a = np.frombuffer(data, dtype="<f4").reshape(shape).copy()
    if a.ndim != 2 or a.shape[0] != 5:
        raise _native.DepthmineError(f"{os.fspath(path)}: shape {a.shape} is not 5×N")
    return a


def read_rgb(path: "os.PathLike[str] | str") -> np.ndarray:
    """An image file as an H×W×3 uint8 array (RGB)."""
    h, w, data = _native.decode_rgb(os.fspath(path))
    return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3).copy()


class YouTube3D(_Base):
    """The images of a ``depthmine mine`` folder (or any folder in the YouTube3D layout:
    ``index.csv`` of ``image,annotation`` paths relative to it).

    ``dataset[i]`` is ``(image, pairs)``: an H×W×3 uint8 RGB array and the 5×N float32
    annotation, passed through ``transform(image, pairs)`` when one is given. The index is read
    once (every path must stay inside ``root``); images and annotations are read per item, so
    worker processes share nothing but paths. ``record(i)`` is the image's line of
    ``records.jsonl`` (score, focal length, video, frame, …) or None.
    """

    def __init__(self, root: "os.PathLike[str] | str", transform: Optional[Callable[[np.ndarray, np.ndarray], Any]] = None):
        self.root = os.fspath(root)
        self.transform = transform
        entries = _native.youtube3d_entries(self.root)
        self.images: List[str] = [os.fspath(e[0]) for e in entries]
        self.annotations: List[str] = [os.fspath(e[1]) for e in entries]
        self._records: List[Optional[str]] = [e[2] for e in entries]

    def __len__(self) -> int:
        return len(self.images)

    def __getitem__(self, index: int) -> Any:
        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} images")
        image = read_rgb(self.images[index])
        pairs = read_annotation(self.annotations[index])
        if self.transform is not None:
            return self.transform(image, pairs)
        return image, pairs

    def record(self, index: int) -> Optional[dict]:
        """The image's record from ``records.jsonl`` (None if the folder has none)."""
        text = self._records[index]
        return None if text is None else json.loads(text)


class DIW(_Base):
    """Depth in the Wild: a CSV of image lines each followed by one pair line
    ``y_A,x_A,y_B,x_B,relation,width,height`` (1-indexed pixels, relation ``<`` or ``>``).

    ``dataset[i]`` is ``(image, pairs)`` with ``pairs`` a 5×1 float32 array in the same
    convention as :class:`YouTube3D` (coordinates ``(pixel + 0.5) / size``, r = +1 when A is
    farther). Relative image paths resolve against ``image_root`` if given, else against the
    CSV's folder.
    """

    def __init__(
        self,
        csv_path: "os.PathLike[str] | str",
        image_root: "Optional[os.PathLike[str] | str]" = None,
        transform: Optional[Callable[[np.ndarray, np.ndarray], Any]] = None,
    ):
        root = None if image_root is None else os.fspath(image_root)
        samples = _native.diw_samples(os.fspath(csv_path), root)
        self.images: List[str] = [os.fspath(s[0]) for s in samples]
        self._pairs = [np.asarray(s[1], dtype=np.float32).reshape(5, 1) for s in samples]
        self.transform = transform

    def __len__(self) -> int:
        return len(self.images)

    def __getitem__(self, index: int) -> Any:
        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} images")
        image, pairs = read_rgb(self.images[index]), self._pairs[index].copy()
        if self.transform is not None:
            return self.transform(image, pairs)
        return image, pairs


def collate_pairs(batch: Sequence[Sample]) -> Tuple[List[Any], List[Any]]:
    """A ``DataLoader`` ``collate_fn`` for samples whose images differ in size and whose pair
    counts differ: lists of images and of pair arrays (as torch tensors when torch is there)."""
    images = [b[0] for b in batch]
    pairs = [b[1] for b in batch]
    try:
        import torch
    except ImportError:
        return images, pairs
    return [torch.from_numpy(i) for i in images], [torch.from_numpy(p) for p in pairs]
