"""What a vehicle is and what it may fly, asked of it when it is discovered or comes back.

:class:`VehicleFacts` is the part of :class:`gcs.vehicle_client.GcsClient` that asks each
vehicle for its AUTOPILOT_VERSION (MAV_CMD_REQUEST_MESSAGE, or
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES where that is not supported: both are answered by the
message itself; :mod:`gcs.autopilot_version` decodes it) and reads the limit parameters its
autopilot's profile names (:meth:`VehicleFacts.refresh_limits`). It uses the client's command
and parameter exchanges (``command_long``, ``param_get``), its telemetry store and its task set.
"""

from __future__ import annotations

import asyncio
import logging
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.autopilot_version import REQUEST_WAIT_S, AutopilotVersion
from gcs.commands import CommandError
from gcs.mission_transfer import RETRIES
from gcs.params import PARAM_TIMEOUT_S, ParamError
from gcs.telemetry import SENSOR_RANGE_PARAMS, SPEED_MAX_PARAM, SPEED_MIN_PARAM
from gcs.vehicle_telemetry import VehicleLimits

__all__ = ["VehicleFacts", "VehicleNotFound"]

log = logging.getLogger(__name__)


class VehicleNotFound(LookupError):
    """No HEARTBEAT has been seen from this system id."""


class VehicleFacts:
    """AUTOPILOT_VERSION and the limit parameters of each vehicle (a part of GcsClient)."""

    versions: dict[int, AutopilotVersion]  # each vehicle's AUTOPILOT_VERSION, once it answered
    missing_params: dict[int, set[str]]  # parameters a vehicle did not answer for (asked once)

    def _keep_version(self, msg) -> None:
        sysid = msg.get_srcSystem()
        if sysid in self.telemetry and msg.get_srcComponent() == self.state(sysid).component_id:
            self.versions[sysid] = AutopilotVersion.from_message(msg)

    def _ask_version(self, sysid: int) -> asyncio.Task:
        task = self._version_tasks.get(sysid)
        if task is None or task.done():
            task = asyncio.get_running_loop().create_task(self._request_version(sysid))
            self._version_tasks[sysid] = task
            self._tasks.add(task)
            task.add_done_callback(self._tasks.discard)
        return task

    async def _request_version(self, sysid: int) -> bool:
        """MAV_CMD_REQUEST_MESSAGE(AUTOPILOT_VERSION), or where that is not supported
        MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES(1); the message itself answers either. True
        once a request was taken (the message follows its ACK)."""
        answer = frozenset({"AUTOPILOT_VERSION"})
        for command, param1 in ((mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
                                (mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)):
            try:
                result = await self.command_long(sysid, command, param1, check=False, effect=lambda m: True,
                                                 effect_messages=answer)
            except (CommandError, VehicleNotFound):
                log.info("system %s: AUTOPILOT_VERSION not answered", sysid)
                return False
            if result == mavlink.MAV_RESULT_ACCEPTED or sysid in self.versions:
                return True
        return False

    async def autopilot_version(self, sysid: int, *, timeout_s: float = REQUEST_WAIT_S) -> AutopilotVersion | None:
        """The vehicle's AUTOPILOT_VERSION: asked for if it was not, waited for up to ``timeout_s``
        (wall); None if it did not answer by then."""
        end = time.monotonic() + timeout_s
        if sysid not in self.versions:
            task = self._ask_version(sysid)
            try:
                taken = await asyncio.wait_for(asyncio.shield(task), timeout_s)
            except (asyncio.TimeoutError, TimeoutError):
                taken = False
            while taken and sysid not in self.versions and time.monotonic() < end:  # it follows the ACK
                await asyncio.sleep(0.02)
        return self.versions.get(sysid)

    async def _fetch_limits(self, sysid: int) -> None:
        try:
            await self.refresh_limits(sysid)
        except (ParamError, VehicleNotFound):
            log.warning("system %s: could not read its limit parameters", sysid)

    async def refresh_limits(self, sysid: int, *, timeout_s: float = PARAM_TIMEOUT_S,
                             retries: int = RETRIES) -> VehicleLimits:
        """Read the speed limits its autopilot's profile names (AIRSPEED_MIN / AIRSPEED_MAX on
        ArduPilot, FW_AIRSPD_MIN / FW_AIRSPD_MAX / FW_AIRSPD_TRIM on PX4) and the sensor-range
        parameter; the vehicle's limits.

        Done automatically when a vehicle is discovered or comes back (``fetch_limits``).
        A sensor-range parameter is optional: asked once, without re-sends; one the vehicle
        does not answer for is in ``missing_params`` and never asked again; none is asked of an
        autopilot whose profile has none (PX4).
        """
        profile = self.state(sysid).profile
        names = profile.limit_params or (SPEED_MIN_PARAM, SPEED_MAX_PARAM)
        await asyncio.gather(*(self.param_get(sysid, n, timeout_s=timeout_s, retries=retries) for n in names))
        missing = self.missing_params.setdefault(sysid, set())
        for name in SENSOR_RANGE_PARAMS if profile.sensor_range_param else ():
            if name in missing:
                continue
            try:
                await self.param_get(sysid, name, timeout_s=timeout_s, retries=0)
                break
            except ParamError:
                missing.add(name)
        return self.telemetry.limits(sysid)
