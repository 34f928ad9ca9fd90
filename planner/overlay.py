"""Polygon overlays (union, intersection, difference) that floating point cannot break.

GEOS's overlay in floating point can fail on nearly coincident edges ("TopologyException:
found non-noded intersection", seen on the union of swaths buffered about tracks 100 m apart
that a surveillance mission accumulates sample by sample). The overlay is then done again with
snap-rounding on a grid of GRID_KM (GEOS OverlayNG's fixed-precision mode, shapely's
``grid_size``; Hobby, "Practical segment intersection with finite precision output",
Computational Geometry 13, 1999), which always succeeds; a millimetre is far below anything the
coverage bookkeeping measures.
"""

from __future__ import annotations

import shapely
from shapely.errors import GEOSException

__all__ = ["GRID_KM", "union_all", "intersection", "difference"]

GRID_KM = 1e-6  # 1 mm


def union_all(geoms):
    try:
        return shapely.union_all(geoms)
    except GEOSException:
        return shapely.union_all([shapely.make_valid(g) for g in geoms], grid_size=GRID_KM)


def intersection(a, b):
    try:
        return shapely.intersection(a, b)
    except GEOSException:
        return shapely.intersection(shapely.make_valid(a), shapely.make_valid(b), grid_size=GRID_KM)


def difference(a, b):
    try:
        return shapely.difference(a, b)
    except GEOSException:
        return shapely.difference(shapely.make_valid(a), shapely.make_valid(b), grid_size=GRID_KM)
