"""The user's controls of a flight in progress: speed-up, pause, simulated faults and repair.

What the viewer's buttons and the runner (:mod:`gcs.runner`) ask of a running
:class:`gcs.executive.FlightExecutive`, which has these methods from :class:`FlightControls`.
Speed-up is the simulator's business: with a ``speedup_control`` (the simulator the run owns) it
goes there; otherwise SIM_SPEEDUP is set on every live vehicle, as ArduPilot SITL and the
project's simulator document it. A fault or a repair is a SIM_ENGINE_MUL / SIM_SENSOR_MUL
written to a simulated vehicle; no other SIM_* parameter is ever written. A parameter that is
not set is logged, never fatal: the mission goes on.
"""

from __future__ import annotations

import asyncio
import logging
from typing import Callable

from gcs.phases import Phase

__all__ = ["FlightControls"]

log = logging.getLogger(__name__)


class FlightControls:
    """The controls, for a driver that has ``client`` (:class:`gcs.vehicle_client.GcsClient`),
    ``core`` (:class:`gcs.mission_core.MissionCore`), ``spawn(coro, name)`` and ``speedup_control``."""

    speedup: float | None = None  # the speed-up as last set
    speedup_control: Callable[[float], None] | None = None
    paused: bool = False
    _resume_speedup: float | None = None  # the speed-up a resume goes back to

    async def set_speedup(self, speedup: float) -> None:
        """A speed-up the user asked for (0 pauses): to ``speedup_control``, else SIM_SPEEDUP on every live vehicle."""
        self.speedup = float(speedup)
        if self.speedup_control is not None:
            self.speedup_control(self.speedup)
            return
        live = [m.sysid for m in self.core.members.values() if m.phase != Phase.LOST]
        await asyncio.gather(*(self._param_set_quiet(s, "SIM_SPEEDUP", speedup) for s in live))

    def pause(self) -> None:
        if not self.paused:
            self.paused, self._resume_speedup = True, self.speedup
            self.spawn(self.set_speedup(0.0), "pause")

    def resume(self) -> None:
        if self.paused:
            self.paused = False
            self.spawn(self.set_speedup(self._resume_speedup or 1.0), "resume")

    def inject_fault(self, vehicle_id: int, k: float) -> None:
        """Ask a simulated vehicle for a loss of effectiveness k (SIM_ENGINE_MUL)."""
        self._set_sim(vehicle_id, "fault", ("SIM_ENGINE_MUL", float(k)))

    def inject_sensor_fault(self, vehicle_id: int, m: float) -> None:
        """Ask a simulated vehicle for a sensor range multiplier m (SIM_SENSOR_MUL)."""
        self._set_sim(vehicle_id, "sensor fault", ("SIM_SENSOR_MUL", float(m)))

    def repair(self, vehicle_id: int) -> None:
        """Ask a simulated vehicle to be healthy again: SIM_ENGINE_MUL and SIM_SENSOR_MUL back to 1."""
        self._set_sim(vehicle_id, "repair", ("SIM_ENGINE_MUL", 1.0), ("SIM_SENSOR_MUL", 1.0))

    def _set_sim(self, vehicle_id: int, what: str, *params: tuple[str, float]) -> None:
        m = self.core.members.get(int(vehicle_id))
        if m is not None:
            for name, value in params:
                self.spawn(self._param_set_quiet(m.sysid, name, value), f"{what} UAV{m.id}")

    async def _param_set_quiet(self, sysid: int, name: str, value: float) -> None:
        try:
            await self.client.param_set(sysid, name, value)
        except Exception as exc:
            log.info("param %s on %d not set: %s", name, sysid, exc)
