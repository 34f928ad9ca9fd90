"""Local east-north km frame <-> WGS-84 (SPEC 2), via pymap3d's ENU conversions."""

from __future__ import annotations

import numpy as np
import pymap3d

from planner.scenario import Origin

__all__ = ["enu_km_to_geodetic", "geodetic_to_enu_km"]


def enu_km_to_geodetic(origin: Origin, xy_km, up_m=0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """East/north km (shape (..., 2)) and height above the origin (m) -> (lat_deg, lon_deg, alt_m)."""
    xy = np.asarray(xy_km, dtype=float)
    if xy.shape[-1] != 2:
        raise ValueError(f"expected xy_km of shape (..., 2), got {xy.shape}")
    lat, lon, alt = pymap3d.enu2geodetic(
        xy[..., 0] * 1000.0, xy[..., 1] * 1000.0, np.asarray(up_m, dtype=float),
        origin.lat_deg, origin.lon_deg, origin.alt_m,
    )
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


def geodetic_to_enu_km(origin: Origin, lat_deg, lon_deg, alt_m=None) -> np.ndarray:
    """WGS-84 lat/lon (deg) -> east/north km, shape (..., 2)."""
    lat = np.asarray(lat_deg, dtype=float)
    lon = np.asarray(lon_deg, dtype=float)
    alt = np.full_like(lat, origin.alt_m) if alt_m is None else np.asarray(alt_m, dtype=float)
    e, n, _ = pymap3d.geodetic2enu(lat, lon, alt, origin.lat_deg, origin.lon_deg, origin.alt_m)
    return np.stack([np.asarray(e) / 1000.0, np.asarray(n) / 1000.0], axis=-1)
