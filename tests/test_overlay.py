"""planner.overlay: overlays that a TopologyException of GEOS's floating-point overlay cannot
break, equal to shapely's where shapely succeeds."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.errors import GEOSException

from planner import overlay

# a self-crossing ring (two triangles meeting at (0.5, 0.5)): GEOS's overlay throws on it
# ("side location conflict"), as it did on a surveillance swath union in flight
BOWTIE = shapely.Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])
BOX = shapely.box(0.5, 0.0, 2.0, 1.0)


def test_what_breaks_shapelys_overlay_is_done_on_a_grid():
    for op in (lambda: shapely.union_all([BOWTIE, BOX]), lambda: shapely.intersection(BOWTIE, BOX),
               lambda: shapely.difference(BOX, BOWTIE)):
        with pytest.raises(GEOSException):
            op()
    # the bowtie made valid is its two triangles, each 1/4: computed by hand
    assert overlay.union_all([BOWTIE, BOX]).area == pytest.approx(0.25 + 1.5, abs=1e-9)  # the left triangle + box
    assert overlay.intersection(BOWTIE, BOX).area == pytest.approx(0.25, abs=1e-9)  # the right triangle
    assert overlay.difference(BOX, BOWTIE).area == pytest.approx(1.5 - 0.25, abs=1e-9)


def test_equal_to_shapely_where_it_succeeds():
    rng = np.random.default_rng(7)
    for _ in range(50):
        a = shapely.LineString(rng.uniform(0, 2, (6, 2))).buffer(0.05)
        b = shapely.LineString(rng.uniform(0, 2, (6, 2))).buffer(0.05)
        assert overlay.union_all([a, b]).equals(shapely.union_all([a, b]))
        assert overlay.intersection(a, b).equals(shapely.intersection(a, b))
        assert overlay.difference(a, b).equals(shapely.difference(a, b))
