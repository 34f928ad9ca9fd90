"""Region division and boustrophedon surveillance lanes (thesis Sec. 4.2-4.3, Figs. 4.2-4.4; SPEC 5).

The thesis divides a 60 km x 10 km border rectangle into equal strips along its length, one per
UAV (Figs. 4.3, 4.4), and each UAV flies a lawnmower path of passes along its strip's length,
spaced by its sensor range (Fig. 4.2), whose length is eq. 4.4:

    D_i = LRA_i * (WRA / SR_i) + WRA.

The geometry is done for any polygon region, in the stages Fields2Cover uses, one module each;
this module is their façade (every name below is importable from here):

1. *Frame* (:mod:`planner.lanes_frame`): the region's long axis is the orientation of its minimum
   rotated rectangle's longest side; the region is rotated into a frame where that axis is +x
   ("length") and y is the width.  All work happens in that frame; results are rotated back to
   the local east-north km frame.
2. *Divide* (:mod:`planner.lanes_division`): cut lines x = const split the region into one strip
   per vehicle, ``equal`` (equal area) or ``balanced`` (all finish together under eqs. 4.4/4.5);
   eq. 4.4 generalised to any polygon strip: D_i = A_i / SR_i + W_i.
3. *Generate* (:mod:`planner.lanes_passes`): passes at (k + 1/2) SR across the strip, each
   spanning the strip inside its swath band, so that the footprints cover the strip.
4. *Order / choose* (:mod:`planner.lanes_passes`): the passes joined into a boustrophedon route,
   from the start corner of least route length (plus distance from an optional entry point).

The route is then re-ordered and extended for a fixed wing's turn radius
(:mod:`planner.lanes_fixed_wing`, not in the thesis).
"""

from __future__ import annotations

from planner.lanes_division import (
    Split,
    Strip,
    _is_box,  # noqa: F401  (planner.surveillance uses it through this module)
    balanced_cuts,
    cut_strips,
    divide_region,
    equal_cuts,
    strip_distance_km,
)
from planner.lanes_fixed_wing import fixed_wing_route
from planner.lanes_frame import LaneFrame, as_region, lane_frame
from planner.lanes_passes import (
    MAX_PASSES,
    LanePlan,
    generate_passes,
    order_passes,
    pass_offsets_km,
    plan_lanes,
    route_length_km,
)

__all__ = [
    "Split",
    "LaneFrame",
    "Strip",
    "LanePlan",
    "as_region",
    "lane_frame",
    "equal_cuts",
    "balanced_cuts",
    "cut_strips",
    "divide_region",
    "strip_distance_km",
    "generate_passes",
    "order_passes",
    "plan_lanes",
    "route_length_km",
    "pass_offsets_km",
    "fixed_wing_route",
    "MAX_PASSES",
]
