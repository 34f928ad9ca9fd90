"""Live 3-D mission view in the browser, served by viser: :class:`MissionViewer`.

The view shows, in the local east-north km frame (x east, y north, z up from home, km): the
operating area with a km grid, radar sites and a ring around each, the Voronoi threat graph
(thesis section 3.3.1, faint), every vehicle's planned path in its own colour, candidate
paths on demand, live vehicles (heading psi of eq. 3.6) with trails, the target, the bases,
the border surveillance region and the lanes of Chapter 4; and a GUI panel with the
mission clock, team and team ETA (eqs. 3.15-3.19), a vehicle table, controls (actuator
fault, pause, speed-up), an event log, layer toggles and two charts (each vehicle's
coordination function with the team window and ETA; surveillance team cost versus alpha,
eqs. 4.1-4.8).

The viewer takes plain data and the typed records of :mod:`gcs.viewer_records`, never
planner or executive objects; :class:`gcs.viewer_feed.ViewerFeed` turns the GCS's news
into viewer calls.  The pieces: :mod:`gcs.viewer_scene` (the static scene),
:mod:`gcs.viewer_vehicles` (paths, lanes, markers, trails), :mod:`gcs.viewer_panel` (GUI),
:mod:`gcs.viewer_plot_data` / :mod:`gcs.viewer_plots` (charts), :mod:`gcs.viewer_mailbox`
(the hand-over between threads), :mod:`gcs.viewer_demo` (``python -m gcs.viewer_demo``).

Threading.  viser runs its own server thread; on top of that every viser call of the
viewer runs on ONE viewer thread.  The public methods validate their input in the
caller's thread (ValueError on bad shapes) and hand it over (see :mod:`gcs.viewer_mailbox`):
``update_vehicles``, ``set_status`` and ``log_event`` only overwrite a "latest" slot, drawn
at most ``max_rate_hz`` times a second (trails at most ``trail_rate_hz``), so the MAVLink
loop can call them at any rate without waiting on the browser.  GUI callbacks
(``on_fault(vehicle_id, k)``, ``on_sensor_fault(vehicle_id, m)``, ``on_repair(vehicle_id)``,
``on_speedup(x)``, ``on_pause(paused)``) run on viser's worker threads; the GCS wraps them
with ``loop.call_soon_threadsafe``.  The server (:mod:`gcs.viewer_server`) binds 127.0.0.1
unless told otherwise; a port that is taken is an error (:class:`PortInUse`), never silently
the next one; ``stop()`` frees the port.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from gcs import viewer_plot_data as plot_data
from gcs.viewer_camera import aim, preset_view
from gcs.viewer_controls import ControlCallbacks
from gcs.viewer_mailbox import Mailbox
from gcs.viewer_nodes import SceneNodes
from gcs.viewer_panel import Panel, PanelText
from gcs.viewer_records import MissionSummary, PanelStatus, VehiclePose, VehicleRow, checked_pose
from gcs.viewer_server import PortInUse, ViewerServer
from gcs.viewer_scene import SceneSpec, add_radar, draw_remaining, draw_scene, remaining_segments, scene_spec
from gcs.viewer_style import CAMERA_PRESETS, LAYERS, SPEEDUP_PRESETS, VEHICLE_COLOURS
from gcs.viewer_vehicles import VehicleLayer, polylines_by_vehicle

__all__ = ["MissionViewer", "PortInUse", "VehiclePose", "VehicleRow", "MissionSummary", "VEHICLE_COLOURS",
           "SPEEDUP_PRESETS", "LAYERS"]

log = logging.getLogger(__name__)

_PATH_KINDS = ("planned", "candidate")


class MissionViewer:
    """The live mission view.  Plain data and viewer records in, never planner objects.

    ``MissionViewer(*, host="127.0.0.1", port=8080, on_fault=None, on_sensor_fault=None,
    on_repair=None, on_speedup=None, on_pause=None, max_rate_hz=10.0, trail_rate_hz=2.0,
    max_trail_points=2000, title="uavcoord")``; ``port=0`` picks a free port (read it back
    from ``port`` / ``url`` after ``start()``); a taken port makes ``start()`` raise
    :class:`PortInUse`.

    All setters may be called before ``start()``; they are applied once it runs.
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        on_fault: Callable[[int, float], Any] | None = None,
        on_sensor_fault: Callable[[int, float], Any] | None = None,
        on_repair: Callable[[int], Any] | None = None,
        on_speedup: Callable[[float], Any] | None = None,
        on_pause: Callable[[bool], Any] | None = None,
        max_rate_hz: float = 10.0,
        trail_rate_hz: float = 2.0,
        max_trail_points: int = 2000,
        title: str = "uavcoord",
    ) -> None:
        self._net = ViewerServer(host, port, title)  # ValueError on a bad port
        if not (max_rate_hz > 0 and trail_rate_hz > 0):
            raise ValueError("max_rate_hz, trail_rate_hz: expected positive rates")
        if max_trail_points < 16:
            raise ValueError(f"max_trail_points: expected >= 16, got {max_trail_points}")
        self._period_s = 1.0 / float(max_rate_hz)
        self._trail_period_s = 1.0 / float(trail_rate_hz)
        self._mail = Mailbox()
        self._server = None  # viser.ViserServer once started
        self._thread: threading.Thread | None = None
        self._started = False
        self._stopped = False
        # Drawn on the viewer thread only:
        self._nodes = SceneNodes()
        self._vehicles = VehicleLayer(self._nodes, max_points=max_trail_points)
        self._spec: SceneSpec | None = None
        self._camera = "Field"
        callbacks = ControlCallbacks(on_fault, on_sensor_fault, on_repair, on_speedup, on_pause)
        self._panel = Panel(nodes=self._nodes, submit=self._mail.submit, log_event=self.log_event,
                            callbacks=callbacks, on_camera=self.set_camera, on_select=self._on_select)
        self._last_trail_push = 0.0

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> "MissionViewer":
        """Start the viser server and the viewer thread; returns self."""
        if self._started:
            raise RuntimeError("MissionViewer.start(): already started (a viewer runs once)")
        self._started = True
        try:
            self._server = self._net.open()
        except PortInUse:
            self._stopped = True
            raise
        self._nodes.scene = self._server.scene
        self._panel.build(self._server)
        self._thread = threading.Thread(target=self._run, name="uavcoord-viewer", daemon=True)
        self._thread.start()
        return self

    def stop(self, *, timeout_s: float = 10.0) -> None:
        """Stop the viewer thread and the server; the port is free when this returns (or at the timeout)."""
        self._mail.close()
        if not self._started or self._stopped:
            self._stopped = True
            return
        self._stopped = True
        deadline = time.monotonic() + timeout_s  # one budget for the thread and the server
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)
        self._net.close(deadline)

    def __enter__(self) -> "MissionViewer":
        return self.start() if not self._started else self

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def port(self) -> int:
        """The bound TCP port (after ``start()``)."""
        return self._net.port

    @property
    def url(self) -> str:
        """``http://host:port`` of the running view (loopback when bound to 0.0.0.0)."""
        return self._net.url

    @property
    def server(self):
        """The underlying ``viser.ViserServer`` (for tests and extensions)."""
        return self._server

    @property
    def events(self) -> list[tuple[float, str]]:
        """Every logged event as (t_s, text), oldest first."""
        return self._mail.events()

    def node_names(self) -> list[str]:
        """Names of the scene nodes this viewer has created and not removed (sorted)."""
        return self._nodes.names()

    def chart(self, key: str) -> plot_data.PlotData | None:
        """What chart ``key`` ("coordination" | "surveillance") shows now (None: none), as drawn."""
        return self._panel.chart_data(key)

    def panel_text(self) -> PanelText:
        """The panel's mission line, vehicle table and event log as drawn (markdown)."""
        return self._panel.text()

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Apply everything submitted so far now (ignoring the rate limit); True when done."""
        if not self._started or self._stopped:
            return False
        return self._mail.request_flush().wait(timeout_s)

    # ------------------------------------------------------------------ scene API (any thread)

    def set_scene(self, *, area_km, radars_km, radar_range_km, target_km, bases_km: Mapping[int, Any],
                  region_km=None, voronoi_segments_km=None, vehicle_ids: Sequence[int],
                  colours: Mapping[int, Sequence[int]] | None = None,
                  altitudes_rel_m: Mapping[int, float] | None = None) -> None:
        """Reset the view to a new scenario.

        area_km (K, 2) polygon; radars_km (R, 2); radar_range_km scalar or (R,) radius of the
        ring drawn around each radar; target_km (2,); bases_km {id: (2,)}; region_km (K, 2)
        border region or None; voronoi_segments_km (S, 2, 2) or None; vehicle_ids; colours
        {id: (r, g, b) 0-255} (default: VEHICLE_COLOURS in id order); altitudes_rel_m {id: m
        above home} puts each vehicle's paths and lanes at its flight level (default:
        ground).  Clears paths, lanes, trails and plots of a previous scene.
        """
        spec = scene_spec(area_km=area_km, radars_km=radars_km, radar_range_km=radar_range_km,
                          target_km=target_km, bases_km=bases_km, region_km=region_km,
                          voronoi_segments_km=voronoi_segments_km, vehicle_ids=vehicle_ids, colours=colours,
                          altitudes_rel_m=altitudes_rel_m)
        self._mail.submit(lambda: self._apply_scene(spec))

    def add_radar(self, position_km, range_km: float, *, voronoi_segments_km=None) -> None:
        """A radar found in flight (a pop-up threat): drawn with the others from now on, its ring
        ``range_km`` (its exposure range); ``voronoi_segments_km`` (S, 2, 2): the new threat graph."""
        p = np.asarray(position_km, dtype=float).reshape(2)
        if not (np.isfinite(p).all() and np.isfinite(range_km) and range_km >= 0):
            raise ValueError(f"add_radar: expected a finite position and range >= 0, got {position_km}, {range_km}")
        voronoi = None if voronoi_segments_km is None else np.asarray(voronoi_segments_km, dtype=float)

        def draw() -> None:
            if self._spec is not None:
                self._spec = add_radar(self._nodes, self._spec, p, float(range_km), voronoi)
        self._mail.submit(draw)

    def set_paths(self, paths_km: Mapping[int, Any], *, kind: str = "planned") -> None:
        """Replace every path of ``kind`` ("planned" | "candidate").

        paths_km {id: (P, 2) array, or a list of (P_j, 2) arrays}; vehicles not in the
        mapping lose their paths of that kind.  Candidates are hidden until their layer is
        toggled on.
        """
        if kind not in _PATH_KINDS:
            raise ValueError(f"kind: expected one of {_PATH_KINDS}, got {kind!r}")
        segs = polylines_by_vehicle(paths_km, name=f"paths_km ({kind})")
        self._mail.submit(lambda: self._vehicles.set_lines(segs, kind))

    def set_lanes(self, lanes_km: Mapping[int, Any]) -> None:
        """Replace the surveillance lanes: {id: (P, 2) lane route, or a list of them}."""
        segs = polylines_by_vehicle(lanes_km, name="lanes_km")
        self._mail.submit(lambda: self._vehicles.set_lines(segs, "lanes"))

    def set_remaining(self, rings_km: Sequence[Any]) -> None:
        """Outline what is left of the border region to sweep: (K, 2) closed rings; none clears it."""
        segs = remaining_segments(rings_km)
        self._mail.submit(lambda: draw_remaining(self._nodes, segs))

    def update_vehicles(self, poses: Mapping[int, VehiclePose]) -> None:
        """Latest vehicle poses: {id: VehiclePose}.

        Cheap at any call rate: it only records the newest pose; the viewer draws at most
        max_rate_hz and appends the trails itself.  ValueError for anything but a
        VehiclePose of finite numbers.
        """
        self._mail.put_poses({int(vid): checked_pose(vid, p) for vid, p in poses.items()})

    def reset_trails(self) -> None:
        """Forget every vehicle's trail (e.g. when a new flight starts)."""
        self._mail.submit(self._vehicles.reset_trails)

    def set_status(self, *, mission_time_s: float, speedup: float, paused: bool, team: Sequence[int],
                   arrival_t_s: float | None, vehicles: Sequence[VehicleRow], phase: str = "strike",
                   swept: float | None = None) -> None:
        """Mission panel: clock, speed-up, pause state, the team of ``phase`` ("strike":
        with its ETA; "surveillance": with how much is swept, ``swept`` of the region or else
        the rows' mean; "ended") and one :class:`VehicleRow` per vehicle.  Latest call wins."""
        rows = tuple(vehicles)
        bad = next((r for r in rows if not isinstance(r, VehicleRow)), None)
        if bad is not None:
            raise ValueError(f"set_status: expected VehicleRow rows, got {type(bad).__name__}")
        self._mail.put_status(PanelStatus(float(mission_time_s), float(speedup), bool(paused),
                                          tuple(int(t) for t in team), None if arrival_t_s is None else float(arrival_t_s),
                                          rows, str(phase), None if swept is None else float(swept)))

    def log_event(self, t_s: float, text: str) -> None:
        """Append a line to the event log (faults, re-plans, allocation, arrivals)."""
        self._mail.log_event(float(t_s), str(text))

    def set_coordination_plot(self, curves: Mapping[int, tuple[Any, Any]], *,
                              window_s: Sequence[tuple[float, float]] = (), arrival_t_s: float | None = None,
                              arrivals_s: Mapping[int, float] | None = None,
                              vehicle_windows_s: Mapping[int, tuple[float, float]] | None = None) -> None:
        """Plot each vehicle's coordination function {id: (theta_s (N,), cost (N,))};
        NaN costs separate the intervals of its arrival set.  window_s: the team window
        intervals; arrival_t_s: the team's arrival time (mission time); tight / loose
        sequencing: ``arrivals_s`` each vehicle's own arrival, ``vehicle_windows_s`` each
        vehicle's window (Fig. 3.5)."""
        curves_c = {int(k): (np.array(v[0], dtype=float), np.array(v[1], dtype=float)) for k, v in curves.items()}
        win = [(float(a), float(b)) for a, b in window_s]
        extra = dict(arrivals_s=dict(arrivals_s or {}), vehicle_windows_s=dict(vehicle_windows_s or {}))
        # Validate now (the caller's thread); colours are attached on the viewer thread.
        plot_data.coordination_plot_data(curves_c, window_s=win, arrival_t_s=arrival_t_s, **extra)

        def draw() -> None:
            colours = {v: self._vehicles.colour(v) for v in curves_c}
            self._panel.draw_chart("coordination", plot_data.coordination_plot_data(
                curves_c, window_s=win, arrival_t_s=arrival_t_s, colours=colours, **extra))
        self._mail.submit(draw)

    def set_surveillance_plot(self, alphas, team_costs: Mapping[str, Any], *, alpha: float | None = None) -> None:
        """Plot surveillance team cost (eq. 4.1) vs alpha, one series per team label, and a
        vertical marker at the scenario's ``alpha`` (the one the team was chosen at)."""
        data = plot_data.surveillance_plot_data(alphas, {str(k): v for k, v in team_costs.items()}, alpha=alpha)
        self._mail.submit(lambda: self._panel.draw_chart("surveillance", data))

    def show_summary(self, summary: MissionSummary) -> None:
        """The mission is over: ``summary`` on top of the panel; the mission controls are
        switched off (the vehicle selector and the camera stay)."""
        if not isinstance(summary, MissionSummary):
            raise ValueError(f"show_summary: expected a MissionSummary, got {type(summary).__name__}")
        self._mail.submit(lambda: self._panel.show_summary(summary))

    def set_camera(self, preset: str) -> None:
        """Frame "Field" (the whole scene), "Region" (the border region) or "Vehicle" (the
        selected vehicle, close enough to tell its lanes apart); a preset with nothing to frame
        yet leaves the camera.  The camera buttons call this too."""
        if preset not in CAMERA_PRESETS:
            raise ValueError(f"camera preset: expected one of {CAMERA_PRESETS}, got {preset!r}")
        self._mail.submit(lambda: self._aim(preset))

    @property
    def camera(self) -> str:
        """The camera preset last applied."""
        return self._camera

    def _aim(self, preset: str) -> None:  # viewer thread
        spec = self._spec
        if spec is None:
            return
        sel = self._panel.controls.selected
        view = preset_view(preset, spec.frame, region_km=spec.region_km,
                           vehicle_km=None if sel is None else self._vehicles.position_km(sel))
        if view is not None:
            self._camera = preset
            aim(self._server, view)

    def _on_select(self, vid: int) -> None:  # viser's thread: a close view follows the selection
        if self._camera == "Vehicle":
            self._mail.submit(lambda: self._aim("Vehicle"))

    # ------------------------------------------------------------------ the viewer thread

    def _run(self) -> None:
        last = 0.0
        while (batch := self._mail.next_batch(last, self._period_s, self._vehicles.any_trail_dirty)) is not None:
            try:
                with self._server.atomic():
                    for op in batch.ops:
                        op()
                now = time.monotonic()
                if batch.forced or now - last >= self._period_s:
                    self._apply_slots(force_trails=batch.forced)
                    last = now
            except Exception:  # never let a drawing error kill the view
                log.exception("viewer update failed")
            for ev in batch.waiters:
                ev.set()

    def _apply_slots(self, *, force_trails: bool) -> None:
        slots = self._mail.take_slots()
        with self._server.atomic():
            for vid, pose in slots.poses.items():
                self._vehicles.draw_pose(vid, pose)
            now = time.monotonic()
            if force_trails or now - self._last_trail_push >= self._trail_period_s:
                self._vehicles.push_trails()
                self._last_trail_push = now
            if slots.status is not None:
                self._panel.draw_status(slots.status)
            if slots.events is not None:
                self._panel.draw_events(slots.events)

    def _apply_scene(self, spec: SceneSpec) -> None:
        self._spec = spec
        self._camera = "Field"
        self._vehicles.reset(spec.colours, spec.altitudes_km, spec.frame.marker_km)
        draw_scene(self._nodes, self._server, spec, self._vehicles.colour)
        self._panel.reset(spec.vehicle_ids)
