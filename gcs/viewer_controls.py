"""The panel's controls: vehicle selector, camera presets, pause, speed-up, faults and repair.

The vehicle selector is a row of plain buttons ("UAV 1", "UAV 2", ...), so a person and a
browser automation script drive it the same way (a click); the selected vehicle is the one
the fault buttons act on and whose position the panel reads out.  Every fault request is
checked first (:func:`gcs.viewer_faults.check_request`): a rejected one or one that changes
nothing is not sent, and the answer is shown under the buttons and logged in the event log.

Callbacks (:class:`ControlCallbacks`) run on viser's worker threads; the GCS hands them to its
own loop.  Widgets are made and changed on the viewer thread only.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from gcs.viewer_faults import REPAIR, FaultCheck, FaultKind, FaultTarget, Request, Verdict, check_request
from gcs.viewer_records import VehicleRow
from gcs.viewer_style import CAMERA_PRESETS, SPEEDUP_PRESETS

__all__ = ["ControlCallbacks", "Controls", "vehicle_label"]

log = logging.getLogger(__name__)

_HEALTHY_MARGIN_MPS = 0.5  # a v_max this close to v_min may be clamped there: its k is not known


@dataclass(frozen=True)
class ControlCallbacks:
    """What the buttons call (None: not offered)."""

    on_fault: Callable[[int, float], Any] | None = None  # (vehicle id, k)
    on_sensor_fault: Callable[[int, float], Any] | None = None  # (vehicle id, m)
    on_repair: Callable[[int], Any] | None = None  # (vehicle id)
    on_speedup: Callable[[float], Any] | None = None
    on_pause: Callable[[bool], Any] | None = None


def vehicle_label(vid: int) -> str:
    return f"UAV {vid}"


def _call(fn, *args) -> None:
    if fn is None:
        return
    try:
        fn(*args)
    except Exception:
        log.exception("viewer callback %r failed", fn)


def _row_value(kind: FaultKind, row: VehicleRow | None) -> float | None:
    """What the vehicle's last row says its multiplier is (None: it cannot tell). A v_max at v_min
    may be clamped there, so its k is not known."""
    if row is None:
        return None
    if kind is FaultKind.SENSOR:
        return row.sensor_mul
    if row.v_max_mps is None or not row.v_max_nominal_mps or row.v_min_mps is None \
            or row.v_max_mps <= row.v_min_mps + _HEALTHY_MARGIN_MPS:
        return None
    return row.v_max_mps / row.v_max_nominal_mps


def fault_target(vid: int, row: VehicleRow | None, sent: dict[tuple[int, FaultKind], tuple[float, float | None]]
                 ) -> FaultTarget:
    """The vehicle as the fault check needs it: its limits from the panel's last row, and its
    multipliers from that row -- unless a request was sent and the row has not shown another
    value since (the vehicle's answer is on its way, or the row cannot show it): then the
    request's value is the one in force."""
    def current(kind: FaultKind) -> float | None:
        now = _row_value(kind, row)
        value, row_at_send = sent.get((vid, kind), (None, None))
        return value if value is not None and (now is None or now == row_at_send) else now

    return FaultTarget(vid, None if row is None else row.v_min_mps, None if row is None else row.v_max_nominal_mps,
                       current(FaultKind.ACTUATOR), current(FaultKind.SENSOR))


class Controls:
    """The Controls folder of one panel (``build`` inside it once the server runs)."""

    def __init__(self, *, submit: Callable[[Callable[[], None]], None], log_event: Callable[[float, str], None],
                 callbacks: ControlCallbacks, on_camera: Callable[[str], None],
                 on_select: Callable[[int], None]) -> None:
        self._submit = submit
        self._log_event = log_event
        self._cb = callbacks
        self._on_camera = on_camera
        self._on_select = on_select
        self._gui: dict[str, Any] = {}
        self._server: Any = None
        self._folder: Any = None
        self._selected: int | None = None
        self._rows: dict[int, VehicleRow] = {}
        self._sent: dict[tuple[int, FaultKind], tuple[float, float | None]] = {}  # -> (value, row's then)
        self._paused_shown = False
        self._enabled = True
        self.mission_time_s = 0.0
        self.last_check: FaultCheck | None = None

    @property
    def selected(self) -> int | None:
        return self._selected

    def widgets(self) -> dict[str, Any]:
        """The controls' widgets by name (for reading back what they show)."""
        return dict(self._gui)

    def build(self, server, folder) -> None:
        """Make the widgets, inside ``folder`` (entered by the caller)."""
        self._server, self._folder = server, folder
        gui, g = server.gui, self._gui
        g["vehicle"] = gui.add_markdown("_no vehicles yet_", order=0.0)
        g["camera"] = gui.add_button_group("Camera", list(CAMERA_PRESETS), order=1.0,
                                           hint="frame the whole field, the border region or the selected vehicle")
        g["pause"] = gui.add_button("Pause", order=2.0, hint="pause / resume the simulated clock")
        g["speedup"] = gui.add_button_group("Speed-up", [f"{x:g}×" for x in SPEEDUP_PRESETS], order=3.0)
        g["fault_k"] = gui.add_number("Fault: k", 0.5, step=0.005, order=4.0,
                                      hint="loss of effectiveness, 0 < k <= 1: v_max = k * nominal v_max")
        g["fault_button"] = gui.add_button("Inject fault", color="red", disabled=True, order=5.0)
        g["sensor_m"] = gui.add_number("Sensor: m", 0.5, step=0.005, order=6.0,
                                       hint="sensor fault, 0 < m <= 1: sensor range = m * nominal")
        g["sensor_button"] = gui.add_button("Inject sensor fault", color="orange", disabled=True, order=7.0)
        g["repair_button"] = gui.add_button("Repair", color="green", disabled=True, order=8.0,
                                            hint="the selected vehicle back to k = 1 and m = 1")
        g["message"] = gui.add_markdown("", order=9.0)
        g["camera"].on_click(lambda e: _call(self._on_camera, str(e.target.value)))
        g["pause"].on_click(self._on_pause_click)
        g["speedup"].on_click(self._on_speedup_click)
        g["fault_button"].on_click(lambda e: self._request(FaultKind.ACTUATOR, self._gui["fault_k"].value))
        g["sensor_button"].on_click(lambda e: self._request(FaultKind.SENSOR, self._gui["sensor_m"].value))
        g["repair_button"].on_click(lambda e: self._request(REPAIR, None))

    # -- viewer thread

    def reset(self, vehicle_ids: Sequence[int]) -> None:
        """A new scene: one selector button per vehicle, the first selected."""
        if self._server is None:
            return
        old = self._gui.pop("selector", None)
        if old is not None:
            old.remove()
        self._rows.clear()
        self._sent.clear()
        self._selected = int(vehicle_ids[0]) if vehicle_ids else None
        if vehicle_ids:
            with self._folder:
                sel = self._server.gui.add_button_group("Vehicle", [vehicle_label(v) for v in vehicle_ids], order=-1.0,
                                                        hint="the vehicle the fault buttons act on")
            sel.on_click(self._on_select_click)
            self._gui["selector"] = sel
        self._set_enabled(self._enabled)
        self._draw_readout()

    def show_rows(self, rows: Sequence[VehicleRow], paused: bool) -> None:
        self._rows = {r.id: r for r in rows}
        self._draw_readout()
        if paused != self._paused_shown:
            self._paused_shown = paused
            self._gui["pause"].label = "Resume" if paused else "Pause"

    def set_enabled(self, on: bool) -> None:
        """Mission controls on or off (off once the mission is over); the selector and camera stay."""
        self._enabled = bool(on)
        self._set_enabled(self._enabled)

    def _set_enabled(self, on: bool) -> None:
        have = self._selected is not None
        for key in ("fault_button", "sensor_button", "repair_button"):
            self._gui[key].disabled = not (on and have)
        self._gui["pause"].disabled = not on
        self._gui["speedup"].visible = on  # viser's button groups cannot be disabled

    def _draw_readout(self) -> None:
        vid = self._selected
        if vid is None:
            self._gui["vehicle"].content = "_no vehicles yet_"
            return
        row = self._rows.get(vid)
        where = "position not known yet"
        if row is not None and row.lat_deg is not None and row.lon_deg is not None:
            ns, ew = ("N" if row.lat_deg >= 0 else "S"), ("E" if row.lon_deg >= 0 else "W")
            where = f"{abs(row.lat_deg):.5f}° {ns}, {abs(row.lon_deg):.5f}° {ew}"
        self._gui["vehicle"].content = f"**Selected** {vehicle_label(vid)} · {where}"

    # -- viser's threads

    def _on_select_click(self, event) -> None:
        try:
            vid = int(str(event.target.value).split()[-1])
        except ValueError:
            return
        self._selected = vid
        self._submit(self._draw_readout)
        _call(self._on_select, vid)

    def _on_pause_click(self, event) -> None:
        want = not self._paused_shown
        self._paused_shown = want
        self._submit(lambda: setattr(self._gui["pause"], "label", "Resume" if want else "Pause"))
        _call(self._cb.on_pause, want)

    def _on_speedup_click(self, event) -> None:
        try:
            x = float(str(event.target.value).rstrip("×"))
        except ValueError:
            return
        _call(self._cb.on_speedup, x)

    def _request(self, kind: Request, value) -> None:
        vid = self._selected
        if vid is None or not self._enabled:
            return
        check = check_request(kind, value, fault_target(vid, self._rows.get(vid), self._sent))
        self.last_check = check
        mark = {Verdict.WARN: "⚠ ", Verdict.REJECT: "✗ "}.get(check.verdict, "")
        self._submit(lambda: setattr(self._gui["message"], "content", f"{mark}{check.message}"))
        self._log_event(self.mission_time_s, f"GUI: {check.message}")
        if not check.send:
            return
        row = self._rows.get(vid)
        if kind is REPAIR:
            for k in (FaultKind.ACTUATOR, FaultKind.SENSOR):
                self._sent[(vid, k)] = (1.0, _row_value(k, row))
            _call(self._cb.on_repair, vid)
            return
        self._sent[(vid, kind)] = (float(check.value), _row_value(kind, row))
        _call(self._cb.on_fault if kind is FaultKind.ACTUATOR else self._cb.on_sensor_fault, vid, float(check.value))
