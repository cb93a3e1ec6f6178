"""depthmine: relative-depth training data from videos, from Python.

The Rust library does the work (the same code and the same bits as the ``depthmine``
command line); this package wraps its results in NumPy arrays:

- :class:`YouTube3D` and :class:`DIW`: map-style datasets of ``(image, pairs)``, usable as
  ``torch.utils.data.Dataset`` (with a ``DataLoader``, ``num_workers > 0`` included) when
  PyTorch is installed, and as plain sequences without it;
- :func:`two_view`: two-view reconstruction of matches (:class:`TwoViewResult`);
- :class:`QANet`: reconstruction quality scores, by the shipped model or a model file;
- :func:`whdr`: the weighted human disagreement rate of a depth map on point pairs.

Errors are :class:`DepthmineError` with the Rust message (which names the file).
"""

from ._native import DepthmineError, __version__
from ._datasets import DIW, YouTube3D, collate_pairs, read_annotation
from ._geometry import Pose, TwoViewResult, read_matches, two_view
from ._qanet import QANet
from ._whdr import whdr

__all__ = [
    "DIW",
    "DepthmineError",
    "Pose",
    "QANet",
    "TwoViewResult",
    "YouTube3D",
    "__version__",
    "collate_pairs",
    "read_annotation",
    "read_matches",
    "two_view",
    "whdr",
]
