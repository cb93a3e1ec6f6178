"""QANet: how good a two-view reconstruction is, from its geometric cues alone."""

from __future__ import annotations

import json
import os
from typing import Any, Iterable, List, Optional

from . import _native
from ._geometry import TwoViewResult


class QANet:
    """A QANet model. ``QANet.default()`` is the model shipped inside depthmine (the one
    ``depthmine mine`` uses); ``QANet.load(path)`` a file from ``depthmine qanet train``.
    Scores are the bits ``depthmine qanet score`` writes (one fixed-order CPU scorer)."""

    def __init__(self, model: Any):
        self._model = model

    @classmethod
    def default(cls) -> "QANet":
        return cls(_native.QaNetModel.shipped())

    @classmethod
    def load(cls, path: "os.PathLike[str] | str") -> "QANet":
        return cls(_native.QaNetModel.load(os.fspath(path)))

    @property
    def sha256(self) -> str:
        """SHA-256 of the model file, as mined records name it (``model_sha256``)."""
        return self._model.sha256

    def score(self, reconstructions: Iterable[Any], max_points: Optional[int] = None) -> List[float]:
        """One score per reconstruction: a :class:`TwoViewResult` that succeeded, a record
        dict or a JSON text (a line of ``depthmine qanet build-set``'s output). Higher is
        better; ``depthmine mine`` keeps scores above τ = 5.61 (the shipped model's)."""
        texts = []
        for k, r in enumerate(reconstructions):
            if isinstance(r, TwoViewResult):
                if r.record is None:
                    raise _native.DepthmineError(f"reconstruction {k} was rejected ({r.rejection}): nothing to score")
                texts.append(r.record)
            elif isinstance(r, dict):
                texts.append(json.dumps(r))
            elif isinstance(r, str):
                texts.append(r)
            else:
                raise TypeError(f"reconstruction {k}: expected a TwoViewResult, dict or JSON str, got {type(r).__name__}")
        if max_points is None:
            return self._model.score(texts)
        return self._model.score(texts, int(max_points))
