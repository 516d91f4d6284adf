"""The registry of segmentation methods: name -> ``f(image, channel, m_per_px, params,
specimen_mask or None, speckle_stats) -> Classified``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ['METHODS', 'register_method']


@dataclass(frozen=True, eq=False)
class _Classified:
    """What a segmentation method returns to :func:`segment`."""

    spec: np.ndarray
    agg: np.ndarray
    threshold: float
    polarity: str
    evidence: dict
    confidence: dict
    scale: dict
    voids: np.ndarray | None = None
    warnings: tuple[str, ...] = ()


#: segmentation methods by name: ``f(image, channel, m_per_px, params, specimen_mask
#: or None, speckle_stats) -> _Classified``
METHODS: dict[str, Callable[..., _Classified]] = {}



def register_method(name: str):
    """Decorator: register a segmentation method under ``name`` in :data:`METHODS`."""

    def deco(fn):
        METHODS[name] = fn
        return fn

    return deco
