"""The coordination chart of a sequenced plan (Fig. 3.5): a vertical line at each vehicle's own
arrival and, for loose sequencing, each vehicle's window, read back from the chart's columns."""

from __future__ import annotations

import numpy as np
import pytest

from gcs import viewer_plot_data as plot_data
from gcs.viewer_feed import coordination_curves, sequence_marks
from planner.rendezvous import RendezvousPlanner
from planner.scenario import load_scenario


def _plan(name):
    s = load_scenario(name)
    p = RendezvousPlanner(s)
    return p.plan(p.healthy_states())


def _drawn(data, label):
    i = data.labels.index(label)
    y = data.columns[1 + i]
    return data.columns[0][np.isfinite(y)]


@pytest.mark.parametrize("name, taus", [("thesis-tight", None), ("thesis-loose", (20.0, 20.0, 30.0))])
def test_each_vehicle_has_its_arrival_line_and_window(name, taus):
    plan = _plan(name)
    marks = sequence_marks(plan)
    data = plot_data.coordination_plot_data(coordination_curves(plan), arrival_t_s=plan.arrival_t_s, **marks)
    assert not any(lab.startswith("arrives at t") for lab in data.labels)  # one line per vehicle instead
    for a in plan.assignments:
        t = plan.arrival_t_s + a.offset_s
        label = next(lab for lab in data.labels if lab.startswith(f"UAV {a.id} T_i"))
        x = _drawn(data, label)
        assert len(x) == 2 and x[0] == pytest.approx(t, abs=1e-9) and x[1] - x[0] < 1e-3
    t_all = [plan.arrival_t_s + a.offset_s for a in plan.assignments]
    assert data.x_range[0] < min(t_all) and max(t_all) < data.x_range[1]  # the axis frames the sequence
    assert data.x_range[1] - data.x_range[0] < 400.0
    if taus is None:
        assert marks["vehicle_windows_s"] == {}
        lines = sorted(_drawn(data, lab)[0] for lab in data.labels if " T_i " in lab)
        assert np.diff(lines) == pytest.approx([40.0, 50.0], abs=1e-9)  # Fig. 3.5, middle
    else:
        for a, (vid, tau) in zip(plan.assignments, zip((1, 2, 3), taus)):
            x = _drawn(data, f"UAV {vid} window")
            assert x[-1] - x[0] == pytest.approx(tau, abs=1e-3)  # the bracket spans the window
            assert x[0] - 1e-9 <= plan.arrival_t_s + a.offset_s <= x[-1] + 1e-9


def test_a_simultaneous_plan_keeps_one_eta_line():
    plan = _plan("thesis")
    assert sequence_marks(plan) == {}
    data = plot_data.coordination_plot_data(coordination_curves(plan), arrival_t_s=plan.arrival_t_s)
    assert sum(lab.startswith("arrives at t") for lab in data.labels) == 1
