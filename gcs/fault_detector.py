"""Loss-of-effectiveness detection from telemetry, when no vehicle reports it (issue 12).

A loss of effectiveness k (thesis 3.4.2) lowers what a vehicle can fly to k * v_max_nominal.
An autopilot that does not announce it (ArduPlane SITL's SIM_ENGINE_MUL, a real engine)
still shows it: asked for more airspeed than it can give, it settles below the command with
the throttle at its stop. :class:`VehicleFaultDetector` (one vehicle; :class:`FleetFaultDetector`
holds one per vehicle id) is sans-I/O: fed :class:`FlightSample` values stamped with the vehicle's
mission time, the airspeed commands the GCS sent and the limit it plans with, it returns a
:class:`Detection` when a fault is confirmed. Each vehicle is tested on its own residual only,
so a fault is isolated to the vehicle whose residual moved.

Healthy response (what must not be called a fault). A sample *counts* only when
 - the command is settled: |v_target - V_at_command| / a_max + SETTLE_S has passed since it
   (the vehicle's acceleration limit, SIM_ACCEL_MAX on mavlink_sim);
 - the airspeed is steady: its least-squares slope over STEADY_WINDOW_S is within
   STEADY_ACCEL_MPS2 (a vehicle still speeding up or slowing down says nothing of its limit;
   this also keeps a commanded slow-down out);
 - the vehicle is level and wings level: |climb| <= CLIMB_GATE_MPS, |bank| <= BANK_GATE_DEG.
   At full throttle a climb trades airspeed for height (TECS: Lambregts 1983, total energy
   rate h' + V V'/g) and a turn's load factor adds induced drag; both legitimately slow a
   vehicle, so those samples are not used, and after one the vehicle is given the time to
   win back the airspeed it lost since it left level flight (lost / a_max + SETTLE_S). A
   descent speeds it up: its samples are left out, with nothing to win back afterwards (at
   its limit ArduPlane sinks and climbs by 1-3 m/s every few seconds; a hold renewed by each
   descent kept every sample out);
 - a deficit is shown at full throttle (>= THROTTLE_SAT_PCT, when the throttle is reported):
   below the command with throttle to spare is the autopilot's choice, not a limit;
 - the airspeed is used, never the ground speed (a wind separates them).
Residual of a counted sample: r = v_target - V, v_target = the command clamped to
[v_min, v_max_ref], v_max_ref the limit the GCS plans with (nominal, reported or detected).
Healthy: r ~ N(0, SIGMA_AIRSPEED_MPS^2); loss of effectiveness below the target: r jumps
by v_target - k v_max_nominal > 0.

Change test: the window-limited GLR of :mod:`gcs.glr_change` for a rise of unknown size in
the mean of z = r / sigma over the last GLR_WINDOW counted samples. An alarm is a detection
once the change holds MIN_SAMPLES counted samples and its size is at least MIN_LOSS_MPS (model
errors the Gaussian bound does not cover: autopilot tracking offsets, gusts).

Estimate: v_hi = k v_max_nominal by recursive least squares with exponential forgetting
(:mod:`gcs.forgetting_ls`) on the model V = v_hi + e of the samples flown at the limit
(counted, and at full throttle or short of the target); forgetting time FORGETTING_TIME_S;
restarted at the GLR's change point, so the estimate is made of post-fault samples only.

Fault instant: traced back from the change point along the deficit against the rate-limited
response (:mod:`gcs.fault_onset`, tolerance ONSET_TOL_MPS).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from gcs.fault_onset import fault_onset
from gcs.forgetting_ls import ForgettingLS
from gcs.glr_change import FALSE_ALARMS_PER_HOUR, GLR_WINDOW, GLR_WINDOW_S, MAX_SAMPLE_HZ, GlrWindow, glr_threshold
from gcs.throttle_watch import ThrottleWatch

__all__ = ["FlightSample", "VehicleModel", "DetectorSettings", "Detection", "VehicleFaultDetector",
           "FleetFaultDetector", "glr_threshold", "FALSE_ALARMS_PER_HOUR", "MAX_SAMPLE_HZ", "GLR_WINDOW"]

G_MPS2 = 9.80665
#: 1 sigma of a steady airspeed about its command: pitot noise plus autopilot tracking (ArduPlane's
#: TECS holds a steady airspeed within ~1-2 m/s); mavlink_sim's is 0, the tests add 0.5 m/s
SIGMA_AIRSPEED_MPS = 1.0
#: the smallest loss reported (5 sigma; k 0.977 at 220 m/s): offsets of that size are tracking
#: errors, not faults; the thesis's faults take 21 and ~10 m/s off the speeds flown
MIN_LOSS_MPS = 5.0
#: the GLR's false-alarm rate, sample rate and window: :mod:`gcs.glr_change`
#: counted post-change samples before a detection: one sample can be a glitch
MIN_SAMPLES = 3
#: throttle at or above this is at its stop (ArduPlane THR_MAX 100 %; VFR_HUD is whole percent)
THROTTLE_SAT_PCT = 95.0
#: gates of the healthy response model (module docstring); SETTLE_S: the margin after a_max says a
#: command is reached (mavlink_sim: exact; ArduPlane's TECS settles with a ~5 s time constant: raise it)
SETTLE_S = 3.0
STEADY_WINDOW_S = 2.0
STEADY_ACCEL_MPS2 = 0.5  # 10 % of mavlink_sim's 5 m/s^2; slope noise over 2 s at 10 Hz and 0.5 m/s: 0.12
MAX_GAP_S = 5.0  # samples further apart do not make a slope (10 Hz per wall second at 50x)
CLIMB_GATE_MPS = 1.0  # at full throttle costs g h'/V ~ 0.07 m/s^2 at 140 m/s: inside the steady gate
#: load factor 1.155 at 30 deg: induced drag +33 %, but at top speed induced drag is ~10 % of the
#: total (parasite-dominated), so ~1 % of airspeed (~1 m/s), well inside MIN_LOSS_MPS
BANK_GATE_DEG = 30.0
#: deficit against the predicted response that marks the fault's onset (3 sigma)
ONSET_TOL_MPS = 3.0
FORGETTING_TIME_S = 30.0
HISTORY_S = 120.0
DEFAULT_ACCEL_MAX_MPS2 = 5.0  # mavlink_sim's SIM_ACCEL_MAX; use less for a real airframe


@dataclass(frozen=True)
class FlightSample:
    """One telemetry sample of a vehicle (VFR_HUD + ATTITUDE), stamped with its mission time."""

    t_s: float  # mission time of the sample, on the vehicle's clock
    airspeed_mps: float  # VFR_HUD.airspeed
    groundspeed_mps: float | None = None  # VFR_HUD.groundspeed: logged, never used (wind)
    throttle_pct: float | None = None  # VFR_HUD.throttle; None: not reported
    climb_mps: float = 0.0  # VFR_HUD.climb
    roll_rad: float | None = None  # ATTITUDE.roll
    turn_rate_rps: float | None = None  # ATTITUDE.yawspeed, used for the bank when roll is None

    def bank_rad(self) -> float:
        """Bank angle: the roll, else that of a coordinated turn at the turn rate, else 0."""
        if self.roll_rad is not None:
            return abs(self.roll_rad)
        if self.turn_rate_rps is not None:
            return abs(math.atan(self.airspeed_mps * self.turn_rate_rps / G_MPS2))
        return 0.0


@dataclass(frozen=True)
class VehicleModel:
    """What the detector knows of a vehicle: its nominal limits."""

    v_min_mps: float
    v_max_nominal_mps: float
    accel_max_mps2: float = DEFAULT_ACCEL_MAX_MPS2

    def __post_init__(self):
        if not (0 < self.v_min_mps <= self.v_max_nominal_mps and self.accel_max_mps2 > 0):
            raise ValueError(f"expected 0 < v_min <= v_max and accel > 0, got {self}")


@dataclass(frozen=True)
class DetectorSettings:
    """The thresholds (defaults: the module's constants, justified there)."""

    sigma_mps: float = SIGMA_AIRSPEED_MPS
    min_loss_mps: float = MIN_LOSS_MPS
    glr_threshold: float = field(default_factory=glr_threshold)
    glr_window: int = GLR_WINDOW
    min_samples: int = MIN_SAMPLES
    throttle_sat_pct: float = THROTTLE_SAT_PCT
    settle_s: float = SETTLE_S
    steady_window_s: float = STEADY_WINDOW_S
    steady_accel_mps2: float = STEADY_ACCEL_MPS2
    climb_gate_mps: float = CLIMB_GATE_MPS
    bank_gate_rad: float = math.radians(BANK_GATE_DEG)
    onset_tol_mps: float = ONSET_TOL_MPS
    forgetting_time_s: float = FORGETTING_TIME_S


@dataclass(frozen=True)
class Detection:
    """A loss of effectiveness seen in the telemetry (times in the vehicle's mission time)."""

    vehicle_id: int
    t_s: float  # estimated fault instant (when it began to limit the vehicle)
    k_estimate: float  # v_max_estimate / nominal v_max
    k_std: float
    v_max_estimate_mps: float
    v_max_std_mps: float
    t_bounds_s: tuple[float, float]  # the fault began limiting the vehicle within these
    detected_at_s: float  # the sample that confirmed it (latency = detected_at_s - true instant)
    glr: float  # 2g at detection
    samples: int  # post-change samples in the estimate


@dataclass(frozen=True)
class _Command:
    t_s: float
    v_mps: float
    v_start_mps: float | None  # healthy airspeed when it was sent (None: unknown)
    settled_s: float | None = None  # kept from the command it corrects (None: computed from this one)


class VehicleFaultDetector:
    """The detector of one vehicle; ``v_max_ref`` starts at the nominal v_max."""

    def __init__(self, vehicle_id: int, model: VehicleModel, settings: DetectorSettings | None = None):
        self.vehicle_id = vehicle_id
        self.model = model
        self.settings = settings or DetectorSettings()
        self.v_max_ref_mps = model.v_max_nominal_mps
        self._cmd: _Command | None = None
        self._hold_until_s = -math.inf  # the end of the settling after the last climb or turn
        self._v_level_mps: float | None = None  # airspeed of the last sample in level flight
        self._last: FlightSample | None = None
        self._recent: deque[tuple[float, float]] = deque()  # (t, V) for the slope
        self._history: deque[tuple[float, float, float]] = deque()  # (t, V, v_pred) for the onset
        self._win = GlrWindow(self.settings.glr_window, GLR_WINDOW_S, columns=2)  # counted: t, z, V, at-limit flag
        self.rls = ForgettingLS(self.settings.forgetting_time_s)
        self.glr = 0.0  # 2g of the latest counted sample
        self.detections: list[Detection] = []
        self.throttle = ThrottleWatch()  # the throttle its speed needs (a suspicion, gcs.speed_probe)

    # ------------------------------------------------------------------ inputs
    def command(self, t_s: float, airspeed_mps: float) -> None:
        """The GCS commanded ``airspeed_mps`` at mission time ``t_s`` (DO_CHANGE_SPEED, a mission's speed item)."""
        last = self._last
        fresh = last is not None and t_s - last.t_s <= MAX_GAP_S
        prev = self._cmd
        if prev is not None and fresh:
            # from where a healthy vehicle would be under the previous command (a limited one lags
            # behind it: its measured airspeed would hide the deficit); a small correction of a
            # settled command needs no new settling (the arrival control sends many)
            v0 = self._v_pred(t_s, last.airspeed_mps)
            target = min(max(float(airspeed_mps), self.model.v_min_mps), self.v_max_ref_mps)
            settled = self._settle_s()
            keep = settled <= t_s and abs(target - v0) <= self.settings.onset_tol_mps
            self._cmd = _Command(float(t_s), float(airspeed_mps), v0, settled if keep else None)
            return
        self._cmd = _Command(float(t_s), float(airspeed_mps), last.airspeed_mps if fresh else None)

    def release(self) -> None:
        """The GCS's command is no longer in force (mission ended, RTL, a mode change, a new mission
        without a speed item): nothing is expected of the airspeed until the next :meth:`command`."""
        self._cmd = None
        self.set_limit(self.v_max_ref_mps)

    def set_limit(self, v_max_mps: float) -> None:
        """The limit the GCS plans with now (reported or accepted); the change test restarts on it,
        and a new limit is a new normal for the throttle."""
        if float(v_max_mps) != self.v_max_ref_mps:
            self.throttle.reset()
        self.v_max_ref_mps, self.glr = float(v_max_mps), 0.0
        self._win.clear()

    @property
    def last_sample(self) -> FlightSample | None:
        return self._last

    # ------------------------------------------------------------------ model
    def v_target(self) -> float | None:
        if self._cmd is None:
            return None
        return min(max(self._cmd.v_mps, self.model.v_min_mps), self.v_max_ref_mps)

    def _settle_s(self) -> float:
        """Mission time from which the vehicle has had time to reach its command."""
        c, m = self._cmd, self.model
        if c.settled_s is not None:
            return c.settled_s
        span = m.v_max_nominal_mps - m.v_min_mps if c.v_start_mps is None else abs(self.v_target() - c.v_start_mps)
        return c.t_s + span / m.accel_max_mps2 + self.settings.settle_s

    def _v_pred(self, t_s: float, v_now: float) -> float:
        """Airspeed of a healthy vehicle: the command reached at no more than a_max."""
        c = self._cmd
        if c is None:
            return v_now
        target = self.v_target()
        if c.v_start_mps is None:
            return target
        step = self.model.accel_max_mps2 * max(t_s - c.t_s, 0.0)
        return target + math.copysign(max(abs(c.v_start_mps - target) - step, 0.0), c.v_start_mps - target)

    def _slope(self) -> float | None:
        """Least-squares airspeed slope (m/s^2) over the recent samples, None with too few."""
        if len(self._recent) < 2:
            return None
        t, v = np.array(self._recent).T
        tc = t - t.mean()
        return float(tc @ (v - v.mean()) / (tc @ tc))

    def _remember(self, s: FlightSample) -> None:
        if self._last is not None and s.t_s - self._last.t_s > MAX_GAP_S:
            self._recent.clear()
        self._recent.append((s.t_s, s.airspeed_mps))
        while len(self._recent) > 2 and self._recent[1][0] <= s.t_s - self.settings.steady_window_s:
            self._recent.popleft()
        self._history.append((s.t_s, s.airspeed_mps, self._v_pred(s.t_s, s.airspeed_mps)))
        while self._history and self._history[0][0] < s.t_s - HISTORY_S:
            self._history.popleft()
        self._last = s

    def _watch_throttle(self, s: FlightSample, r: float) -> None:
        """Steady flight on the command, below the throttle's stop, feeds the throttle's characteristic."""
        if s.throttle_pct is None:
            return
        cfg = self.settings
        if s.t_s >= self._settle_s() and s.bank_rad() <= cfg.bank_gate_rad and abs(r) <= cfg.onset_tol_mps \
                and s.throttle_pct < cfg.throttle_sat_pct:
            self.throttle.add(s.t_s, s.airspeed_mps, s.throttle_pct, s.climb_mps)
        else:
            self.throttle.interrupt()

    def _counts(self, s: FlightSample, r: float) -> tuple[bool, bool]:
        """(the sample counts, it was flown at the limit)."""
        cfg = self.settings
        if s.climb_mps > cfg.climb_gate_mps or s.bank_rad() > cfg.bank_gate_rad:
            # a manoeuvre that may slow the vehicle: it has to win back what it lost since it left
            # level flight (at a_max) before its airspeed says anything of its limit again
            if self._v_level_mps is None:
                self._v_level_mps = s.airspeed_mps
            lost = max(self._v_level_mps - s.airspeed_mps, 0.0)
            self._hold_until_s = max(self._hold_until_s, s.t_s + lost / self.model.accel_max_mps2 + cfg.settle_s)
            return False, False
        if s.climb_mps < -cfg.climb_gate_mps:
            return False, False  # a descent speeds the vehicle up: left out, but there is nothing to win back
        self._v_level_mps = s.airspeed_mps
        slope = self._slope()
        if slope is None or abs(slope) > cfg.steady_accel_mps2 or s.t_s < max(self._settle_s(), self._hold_until_s):
            return False, False
        saturated = s.throttle_pct is not None and s.throttle_pct >= cfg.throttle_sat_pct
        short = r > cfg.onset_tol_mps
        if short and s.throttle_pct is not None and not saturated:
            return False, False  # below the command with throttle to spare: not a limit
        return True, saturated or short

    # ------------------------------------------------------------------ the test
    def update(self, s: FlightSample) -> Detection | None:
        """Take one sample (in time order; a repeated or older stamp is ignored)."""
        if self._last is not None and s.t_s <= self._last.t_s:
            return None
        self._remember(s)
        target = self.v_target()
        if target is None:
            return None
        r = target - s.airspeed_mps
        self._watch_throttle(s, r)
        counted, at_limit = self._counts(s, r)
        if not counted:
            return None
        if at_limit:
            self.rls.update(s.t_s, s.airspeed_mps)
        self._win.add(s.t_s, r / self.settings.sigma_mps, s.airspeed_mps, float(at_limit))
        return self._test(s.t_s)

    def _test(self, t_now: float) -> Detection | None:
        cfg = self.settings
        self.glr, n_post = self._win.statistic()
        if self.glr < cfg.glr_threshold or n_post < cfg.min_samples:
            return None
        post = self._win.after_change(n_post)
        if post[:, 1].mean() * cfg.sigma_mps < cfg.min_loss_mps or not post[:, 3].any():
            return None
        return self._detect(t_now, post)

    def _detect(self, t_now: float, post: np.ndarray) -> Detection:
        self.rls = ForgettingLS(self.settings.forgetting_time_s)
        for t, _, v, at_limit in post:
            if at_limit:
                self.rls.update(float(t), float(v))
        v_hi, nominal = self.rls.theta, self.model.v_max_nominal_mps
        v_std = self.settings.sigma_mps * math.sqrt(self.rls.p)
        t_fault, bounds = fault_onset(self._history, float(post[0, 0]), self.model.accel_max_mps2,
                                      self.settings.onset_tol_mps)
        det = Detection(self.vehicle_id, t_s=float(t_fault), k_estimate=v_hi / nominal, k_std=v_std / nominal,
                        v_max_estimate_mps=v_hi, v_max_std_mps=v_std, t_bounds_s=bounds,
                        detected_at_s=t_now, glr=self.glr, samples=self.rls.n)
        self.detections.append(det)
        self.set_limit(v_hi)
        return det

    def estimate(self) -> tuple[float, float] | None:
        """The running estimate (v_hi m/s, its std) from the samples flown at the limit, if any."""
        if self.rls.theta is None:
            return None
        return self.rls.theta, self.settings.sigma_mps * math.sqrt(self.rls.p)


class FleetFaultDetector:
    """One :class:`VehicleFaultDetector` per vehicle id; a fault is isolated by whose test fires."""

    def __init__(self, models: Mapping[int, VehicleModel], settings: DetectorSettings | None = None):
        settings = settings or DetectorSettings()
        self.vehicles = {vid: VehicleFaultDetector(vid, m, settings) for vid, m in models.items()}

    def __getitem__(self, vehicle_id: int) -> VehicleFaultDetector:
        return self.vehicles[vehicle_id]

    def update(self, vehicle_id: int, sample: FlightSample) -> Detection | None:
        return self.vehicles[vehicle_id].update(sample)

    def command(self, vehicle_id: int, t_s: float, airspeed_mps: float) -> None:
        self.vehicles[vehicle_id].command(t_s, airspeed_mps)

    def set_limit(self, vehicle_id: int, v_max_mps: float) -> None:
        self.vehicles[vehicle_id].set_limit(v_max_mps)

    def release(self, vehicle_id: int) -> None:
        self.vehicles[vehicle_id].release()
