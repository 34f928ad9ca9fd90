"""The mission viewer's GUI panel: mission line and vehicle table, charts, controls, event
log and layer toggles.

Folders, top to bottom, so that the mission and both charts are on screen without scrolling:
*Mission* (once the mission is over, its summary; the clock, speed-up, the current phase's
team -- the strike team with its ETA, thesis eqs. 3.15-3.19, then the surveillance team with
how much of the strips is swept -- one row per vehicle, and the selected vehicle's lat/lon),
*Plots* (coordination functions, surveillance cost vs alpha), *Controls*
(:mod:`gcs.viewer_controls`: vehicle selector, camera, pause, speed-up, faults, repair),
*Event log* (newest first) and *Layers* (collapsed).

The ``draw_*``, ``show_summary`` and ``reset`` methods run on the viewer thread.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

from gcs.viewer_controls import ControlCallbacks, Controls
from gcs.viewer_nodes import SceneNodes
from gcs.viewer_plot_data import PlotData
from gcs.viewer_plots import add_chart
from gcs.viewer_records import MissionSummary, PanelStatus, VehicleRow
from gcs.viewer_style import LAYERS, fmt

__all__ = ["Panel", "PanelText", "CHARTS", "status_markdown", "table_markdown"]

#: Charts of the Plots folder: key -> (title, x label, y label, order in the folder).
CHARTS: dict[str, tuple[str, str, str, float]] = {
    "coordination": ("coordination functions", "arrival time θ (s)", "cost", 0.0),
    "surveillance": ("surveillance cost vs alpha", "alpha", "team cost", 2.0),
}
PHASE_TITLES = {"": "Strike", "strike": "Strike", "surveillance": "Surveillance", "ended": "Mission over"}


class PanelText(NamedTuple):
    """The panel's markdown as shown: mission line, vehicle table, event log, summary, the
    fault controls' last answer and the selected vehicle's line."""

    status: str
    vehicles: str
    events: str
    summary: str = ""
    message: str = ""
    selected: str = ""


def _swept(rows: Sequence[VehicleRow]) -> str:
    got = [r.coverage for r in rows if r.coverage is not None]
    return "" if not got else f" · **swept** {100.0 * sum(got) / len(got):.0f} %"


def status_markdown(s: PanelStatus) -> str:
    """The mission line: clock and speed-up, then the phase's team (and its ETA or sweep)."""
    team = ", ".join(str(t) for t in s.team) or "–"
    paused = " · **paused**" if s.paused else ""
    title = PHASE_TITLES.get(s.phase, s.phase.capitalize())
    second = f"**{title}** team {team}"
    if s.phase in ("", "strike"):
        second += f" · **arrives at** t = {fmt(s.arrival_t_s, '.1f', ' s')}"  # a clock time (the ETA is a duration)
    elif s.swept is not None:
        second += f" · **swept** {100.0 * s.swept:.0f} % of the region"
    else:
        second += _swept(s.vehicles)
    return f"**Mission time** {s.mission_time_s:.1f} s · **speed-up** {s.speedup:g}×{paused}  \n{second}"


def table_markdown(rows: Sequence[VehicleRow]) -> str:
    lines = ["| UAV | state | speed m/s | cost | limits m/s | swept |", "|---|---|---|---|---|---|"]
    for r in rows:
        swept = "–" if r.coverage is None else f"{100.0 * r.coverage:.0f} %"
        lines.append(f"| {r.id} | {r.state or '–'} | {fmt(r.speed_mps, '.1f')} | {fmt(r.cost, '.4f')} | "
                     f"{fmt(r.v_min_mps, '.0f')}–{fmt(r.v_max_mps, '.0f')} | {swept} |")
    return "\n".join(lines) if rows else ""


class Panel:
    """The GUI panel of one viewer; ``build`` once the server runs."""

    def __init__(self, *, nodes: SceneNodes, submit: Callable[[Callable[[], None]], None],
                 log_event: Callable[[float, str], None], callbacks: ControlCallbacks,
                 on_camera: Callable[[str], None], on_select: Callable[[int], None]) -> None:
        self._nodes = nodes
        self._submit = submit
        self.controls = Controls(submit=submit, log_event=log_event, callbacks=callbacks, on_camera=on_camera,
                                 on_select=on_select)
        self._server: Any = None
        self._gui: dict[str, Any] = {}
        self._charts: dict[str, tuple[Any, Any]] = {}  # key -> (chart, legend)
        self._chart_data: dict[str, PlotData] = {}

    def build(self, server) -> None:
        self._server = server
        gui = server.gui
        gui.configure_theme(control_width="large", show_share_button=False, brand_color=(31, 119, 180))
        gui.main_panel.dock_right()  # the panel never covers the scene
        g = self._gui
        with gui.add_folder("Mission", order=0):
            g["summary"] = gui.add_markdown("", visible=False)
            g["status"] = gui.add_markdown("**Mission time** – · waiting for the GCS")
            g["vehicles"] = gui.add_markdown("")
        g["plots"] = gui.add_folder("Plots", order=1)
        with gui.add_folder("Controls", order=2) as folder:
            self.controls.build(server, folder)
        with gui.add_folder("Event log", order=3):
            g["events"] = gui.add_markdown("_no events yet_")
        with gui.add_folder("Layers", order=4, expand_by_default=False):
            for key, (label, on) in LAYERS.items():
                cb = gui.add_checkbox(label, on)
                cb.on_update(self._layer_callback(key))
                g[f"layer_{key}"] = cb

    def _layer_callback(self, key: str):
        def cb(event) -> None:  # viser's worker thread
            on = bool(event.target.value)
            self._submit(lambda: self._nodes.set_layer(key, on))
        return cb

    # -- drawing (viewer thread)

    def reset(self, vehicle_ids: Sequence[int]) -> None:
        """A new scene: the controls offer its vehicles; the charts and the summary go."""
        self.controls.reset(vehicle_ids)
        for key in list(self._charts):
            self._remove_chart(key)
        if "summary" in self._gui:
            self._gui["summary"].content = ""
            self._gui["summary"].visible = False

    def draw_status(self, s: PanelStatus) -> None:
        self.controls.mission_time_s = s.mission_time_s
        self._gui["status"].content = status_markdown(s)
        self._gui["vehicles"].content = table_markdown(s.vehicles)
        self.controls.show_rows(s.vehicles, s.paused)

    def draw_events(self, events: Sequence[tuple[float, str]]) -> None:
        """The newest events (as ``(t_s, text)``, oldest first), shown newest first."""
        if events:
            self._gui["events"].content = "  \n".join(f"`{t:8.1f} s` {msg}" for t, msg in reversed(events))

    def show_summary(self, summary: MissionSummary) -> None:
        """The mission is over: its summary on top, the mission controls off."""
        mark = "✓" if summary.succeeded else "✗"
        body = "".join(f"\n- {line}" for line in summary.lines)
        self._gui["summary"].content = f"#### {mark} {summary.headline}\n{body}"
        self._gui["summary"].visible = True
        self.controls.set_enabled(False)

    def draw_chart(self, key: str, data: PlotData) -> None:
        """Replace chart ``key`` (one of CHARTS) by ``data``."""
        title, xlabel, ylabel, order = CHARTS[key]
        self._remove_chart(key)
        with self._gui["plots"]:
            self._charts[key] = add_chart(self._server.gui, data, title=title, xlabel=xlabel, ylabel=ylabel,
                                          order=order)
        self._chart_data[key] = data

    def _remove_chart(self, key: str) -> None:
        self._chart_data.pop(key, None)
        for h in self._charts.pop(key, ()):
            h.remove()

    # -- reading back (any thread; for tests and captions)

    def chart_data(self, key: str) -> PlotData | None:
        """What chart ``key`` shows (None: no chart)."""
        return self._chart_data.get(key)

    def text(self) -> PanelText:
        """The panel's markdown as last drawn (empty before ``build``)."""
        g = {**self._gui, **{f"c_{k}": v for k, v in self.controls.widgets().items()}}
        return PanelText(*(str(g[k].content) if k in g else ""
                           for k in ("status", "vehicles", "events", "summary", "c_message", "c_vehicle")))
