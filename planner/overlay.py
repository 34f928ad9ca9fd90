"""Polygon overlays (union, intersection, difference) that floating point cannot break.

GEOS's overlay in floating point can fail on nearly coincident edges ("TopologyException:
found non-noded intersection", seen on the union of swaths buffered about tracks 100 m apart
that a surveillance mission accumulates sample by sample). The overlay is then done again with
snap-rounding on a grid of GRID_KM (GEOS OverlayNG's fixed-precision mode, shapely's
``grid_size``; Hobby, "Practical segment intersection with finite precision output",
Computational Geometry 13, 1999), on the polygonal parts of the inputs made valid (the overlays here are of areas), which
succeeds; a millimetre is far below anything the coverage bookkeeping measures.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.errors import GEOSException
from shapely.geometry import MultiPolygon, Polygon

__all__ = ["GRID_KM", "union_all", "intersection", "difference"]

GRID_KM = 1e-6  # 1 mm


def _areal(g):
    """The polygonal part of ``g`` made valid (make_valid may leave lines and points beside the
    areas, which a snap-rounded overlay refuses as mixed-dimension input); arrays element-wise."""
    if isinstance(g, np.ndarray):
        return np.array([_areal(x) for x in g.ravel()], dtype=object).reshape(g.shape)
    parts = [p for p in shapely.get_parts(shapely.make_valid(g)) if isinstance(p, (Polygon, MultiPolygon))]
    return shapely.union_all(parts, grid_size=GRID_KM) if parts else Polygon()


def union_all(geoms):
    try:
        return shapely.union_all(geoms)
    except GEOSException:
        return shapely.union_all([_areal(g) for g in geoms], grid_size=GRID_KM)


def intersection(a, b):
    try:
        return shapely.intersection(a, b)
    except GEOSException:
        return shapely.intersection(_areal(a), _areal(b), grid_size=GRID_KM)


def difference(a, b):
    try:
        return shapely.difference(a, b)
    except GEOSException:
        return shapely.difference(_areal(a), _areal(b), grid_size=GRID_KM)
