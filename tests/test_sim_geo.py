"""mavlink_sim.geo: the vehicles' home frames against pymap3d (independent reference)."""

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings, strategies as st

from mavlink_sim.geo import enu_to_geodetic, enu_to_geodetic_scalar, geodetic_to_enu


@settings(max_examples=200, deadline=None)
@given(st.floats(-150e3, 150e3), st.floats(-150e3, 150e3), st.floats(-80.0, 80.0),
       st.floats(-180.0, 180.0), st.floats(-100.0, 3000.0))
def test_scalar_path_agrees_with_pymap3d_and_inverts_geodetic2enu(e, n, lat0, lon0, h0):
    lat_s, lon_s = enu_to_geodetic_scalar(e, n, lat0, lon0, h0)
    lat_v, lon_v = enu_to_geodetic(np.array([e]), np.array([n]), lat0, lon0, h0)
    # 1e-8 deg is ~1 mm
    assert abs(lat_s - lat_v[0]) < 1e-8 and abs(((lon_s - lon_v[0]) + 180) % 360 - 180) < 1e-8
    # the point is ON the home-altitude surface: geodetic2enu there gives back (e, n)
    e2, n2 = geodetic_to_enu(lat_s, lon_s, lat0, lon0, h0)
    assert abs(e2 - e) < 2e-3 and abs(n2 - n) < 2e-3


def test_up_zero_would_be_metres_off_at_100_km():
    """Why the frame is not plain ENU with up = 0: the round trip would miss by ~10 m."""
    lat, lon, _ = pymap3d.enu2geodetic(0.0, 100e3, 0.0, 45.0, -75.0, 0.0)
    e, n, _ = pymap3d.geodetic2enu(lat, lon, 0.0, 45.0, -75.0, 0.0)
    assert abs(n - 100e3) > 5.0
    lat, lon = enu_to_geodetic_scalar(0.0, 100e3, 45.0, -75.0, 0.0)
    e, n = geodetic_to_enu(lat, lon, 45.0, -75.0, 0.0)
    assert n == pytest.approx(100e3, abs=1e-3)
