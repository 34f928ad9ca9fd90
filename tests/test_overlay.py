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


def test_lines_beside_the_areas_do_not_break_the_grid_overlay():
    """make_valid of a ring that doubles back on itself leaves a line beside the area; a
    snap-rounded overlay refuses such mixed input, so only the areas are overlaid."""
    spiky = shapely.Polygon([(0, 0), (1, 0), (1, 1), (1, 2), (1, 1), (0, 1)])  # a spike out and back
    mixed = shapely.GeometryCollection([shapely.box(0, 0, 1, 1), shapely.LineString([(1, 1), (1, 2)])])
    with pytest.raises(GEOSException):
        shapely.intersection(mixed, BOWTIE, grid_size=overlay.GRID_KM)
    assert overlay.intersection(mixed, BOWTIE).area == pytest.approx(0.5, abs=1e-9)  # the bowtie's two triangles
    assert overlay.intersection(spiky, BOWTIE).area == pytest.approx(0.5, abs=1e-9)
    bands = np.array([shapely.box(0, 0, 2, 0.5), shapely.box(0, 0.5, 2, 1.0)])
    pieces = overlay.intersection(BOWTIE, bands)  # element-wise, as the lanes cut a strip into bands
    assert [round(p.area, 9) for p in pieces] == [0.25, 0.25]
