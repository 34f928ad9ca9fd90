"""Simulated kinematic fixed-wing vehicles as MAVLink 2 endpoints on UDP and TCP, presenting as ArduPlane.

Knows nothing of planner or gcs: any GCS (QGroundControl, MAVProxy, MAVSDK) can fly them, and
to each they look and behave like ArduPlane (see docs/sim.md). Mission items are
:class:`mavwire.MissionItem`, the one item shared with the GCS side.

Sans-I/O vehicle cores: vehicle (SimVehicle: messages and time in, an outbox out),
plane_modes (ArduPlane's modes and base mode), navigation (modes, arming, legs, mission
execution), takeoff (the climb), commands (COMMAND_LONG / COMMAND_INT dispatch table),
mission_protocol (vehicle side of the mission protocol, ArduPilot's rules and timing),
mission_store (items as ArduPilot stores them, home at 0), params (parameter table, SIM_* fault
parameters), streams (telemetry rates), telemetry (message builders), outbox (messages with
destinations), airframe (a vehicle's row of the Fleet).
The driver and its parts: simulator (Simulator: endpoints, Fleet, stepping, outboxes sent),
views (its read-only accessors), stepping (simulated time on the dt grid, events interpolated),
io_thread (one selector thread), endpoint (UDP socket + pymavlink codec, signing, drop counters),
tcp_link (every vehicle on one TCP server or client), kinematics (eq. 3.6, vectorised, L1
guidance), clock (speed-up / lock-step, Instant), geo (home-centred frames), config
(VehicleConfig, StartState, ScheduledFault; FaultKind is :class:`mavwire.faults.FaultKind`, the
GCS's too), signing (key derivation), threats
(HiddenThreat: pop-up radars the vehicles find in flight, ThreatWatch).
"""

from mavlink_sim.clock import Instant
from mavlink_sim.config import ScheduledFault, StartState, VehicleConfig, parse_fault_spec
from mavlink_sim.endpoint import LinkCounters
from mavlink_sim.plane_modes import PlaneMode
from mavlink_sim.simulator import Simulator
from mavlink_sim.threats import HiddenThreat
from mavwire.faults import FaultKind

__all__ = ["VehicleConfig", "ScheduledFault", "FaultKind", "parse_fault_spec", "Simulator", "LinkCounters",
           "PlaneMode", "StartState", "Instant", "HiddenThreat"]
