"""The record of each mission a vehicle took, as the report keeps it (:meth:`gcs.report.MissionRecord.uploaded`).

Called by the mission hand-over (:mod:`gcs.mission_handover`) for every vehicle whose upload was
verified: the vehicle, the mission time the upload was asked for
(:attr:`gcs.mission_actions.UploadMissions.t_s`), what for (its purpose and the strike plan's
reason), the items as sent, and the vehicle's home as the simulated vehicles are homed
(:func:`gcs.fleet.sim_configs`): its base, at the origin's altitude. ``uavcoord export
--from-report`` writes these missions out (:func:`gcs.flight_export.reported_missions`).
"""

from __future__ import annotations

from planner.geodesy import enu_km_to_geodetic

__all__ = ["base_home_degE7", "record_upload"]


def base_home_degE7(scenario, vid: int) -> tuple[int, int, float]:
    """Vehicle ``vid``'s base: (lat, lon) in 1e-7 deg, the origin's altitude (m above mean sea level)."""
    lat, lon, _ = enu_km_to_geodetic(scenario.origin, [scenario.vehicle(vid).base_km])
    return int(round(float(lat[0]) * 1e7)), int(round(float(lon[0]) * 1e7)), float(scenario.origin.alt_m)


def record_upload(record, scenario, vid: int, request, items) -> None:
    """Vehicle ``vid`` took ``items`` of the :class:`gcs.mission_actions.UploadMissions` ``request``."""
    record.uploaded(vid, request.t_s, request.purpose.value, None if request.reason is None else str(request.reason),
                    items, home=base_home_degE7(scenario, vid))
