"""Helpers of the mission core tests that place a vehicle by hand: :func:`first_leg_placer` puts
a strike member on its first leg's line, behind its first waypoint, so far back that even at its
v_max it reaches the target a given time after the team's planned arrival (gcs.arrival's bounds
computed here, independently of the core under test)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from gcs.arrival import arrival_bounds


def first_leg_placer(core, fleet, vid: int, planned_t_s: float, t_s: float) -> Callable[[float], float]:
    """``place(extra_s)``: member ``vid`` (its fleet limits as they are now) moved backwards along
    its first leg so that, at mission time ``t_s``, its earliest arrival at v_max is ``extra_s``
    after ``planned_t_s`` (negative: before); returns that earliest arrival."""
    m = core.members[vid]
    wp = np.asarray(m.waypoints_km)
    back = (wp[0] - wp[1]) / np.hypot(*(wp[0] - wp[1]))  # backwards along its first leg
    v_min, v_max = fleet.limits[vid].v_min_mps, fleet.limits[vid].v_max_mps

    def place(extra_s: float) -> float:
        early0, _, _ = arrival_bounds(tuple(wp[0]), m.waypoints_km, 1, fleet.psi[vid], t_s, v_min, v_max)
        fleet.pos[vid] = tuple(wp[0] + back * ((planned_t_s + extra_s - early0) * v_max / 1000))
        return arrival_bounds(fleet.pos[vid], m.waypoints_km, 1, fleet.psi[vid], t_s, v_min, v_max)[0]

    return place
