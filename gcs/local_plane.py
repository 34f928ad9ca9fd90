"""Telemetry positions in the scenario's frame: km east/north on the origin's tangent plane.

Plans become mission items by :func:`planner.geodesy.enu_km_to_geodetic` at up = 0 (a point of
the origin's tangent plane, its altitude then dropped); :func:`plane_km` is the exact inverse
for a vehicle's reported latitude/longitude, at any distance (the scenario reader's
:func:`planner.scenario_positions.latlon_to_plane_km` refuses points beyond the frame).
"""

from __future__ import annotations

import pymap3d

from planner.scenario import Origin

__all__ = ["plane_km"]


def plane_km(origin: Origin, lat_deg: float, lon_deg: float) -> tuple[float, float]:
    """Local east/north km of the point of the origin's tangent plane (up = 0) seen at lat/lon.

    The exact inverse of how plans become mission items (``enu_km_to_geodetic(origin, xy, up=0)``,
    altitude dropped): the plane rises d^2/2R above the ellipsoid (~160 m at 45 km), so a plain
    ``geodetic_to_enu_km`` at the origin's altitude would be off by ~1 m there.  Two fixed-point
    steps on the height reach well under a millimetre.
    """
    h = origin.alt_m
    for _ in range(3):
        e, n, u = pymap3d.geodetic2enu(lat_deg, lon_deg, h, origin.lat_deg, origin.lon_deg, origin.alt_m)
        h -= u
    return float(e) / 1000.0, float(n) / 1000.0
