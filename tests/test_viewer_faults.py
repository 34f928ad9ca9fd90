"""The panel's fault controls (gcs.viewer_faults, gcs.viewer_controls): what a request may send,
checked as a pure function and then driven in headless Chromium with plain clicks -- the
vehicle selector, k = 1.7 rejected and never sent, k = 0.3 sent with a warning, the same k
again "no change", a sensor fault and a repair each reaching their own callback."""

from __future__ import annotations

import queue
import time

import pytest

from browser import viewing
from gcs.viewer import MissionViewer, VehicleRow
from gcs.viewer_controls import fault_target
from gcs.viewer_faults import REPAIR, FaultTarget, Verdict, check_request
from mavwire.faults import FaultKind
from planner.scenario import load_scenario

SC = load_scenario("thesis")
HEALTHY = FaultTarget(2, v_min_mps=89.0, v_max_nominal_mps=220.0, k=1.0, sensor_mul=1.0)


@pytest.mark.parametrize("value", [1.7, 0.0, -0.2, float("nan"), float("inf"), None, "abc"])
def test_a_multiplier_outside_0_1_is_rejected_never_clamped(value):
    for kind in (FaultKind.ACTUATOR, FaultKind.SENSOR):
        c = check_request(kind, value, HEALTHY)
        assert c.verdict is Verdict.REJECT and not c.send and c.value is None
        assert "must be in (0, 1]" in c.message and c.message.startswith("UAV2")


def test_k_below_v_min_is_sent_with_a_warning_and_the_numbers():
    c = check_request(FaultKind.ACTUATOR, 0.3, HEALTHY)
    assert c.verdict is Verdict.WARN and c.send and c.value == 0.3
    assert "66 m/s is below v_min 89 m/s" in c.message  # 0.3 * 220 = 66
    edge = 89.0 / 220.0  # exactly v_min: no warning
    assert check_request(FaultKind.ACTUATOR, edge, HEALTHY).verdict is Verdict.SEND
    assert check_request(FaultKind.ACTUATOR, 1.0, HEALTHY).verdict is Verdict.NO_CHANGE  # k = 1 is no repair


def test_the_same_value_again_is_no_change_and_a_repair_is_its_own_request():
    faulty = FaultTarget(1, 89.0, 220.0, k=0.545, sensor_mul=0.8)
    c = check_request(FaultKind.ACTUATOR, 0.5452, faulty)  # equal to three decimals
    assert c.verdict is Verdict.NO_CHANGE and not c.send and "already has k = 0.545: no change" in c.message
    assert check_request(FaultKind.SENSOR, 0.8, faulty).verdict is Verdict.NO_CHANGE
    assert check_request(FaultKind.SENSOR, 0.5, faulty).verdict is Verdict.SEND
    rep = check_request(REPAIR, None, faulty)
    assert rep.verdict is Verdict.SEND and rep.kind is REPAIR and rep.value is None
    assert check_request(REPAIR, None, HEALTHY).verdict is Verdict.NO_CHANGE
    unknown = FaultTarget(3)  # nothing known yet: no warning can be given, the request goes
    assert check_request(FaultKind.ACTUATOR, 0.3, unknown).verdict is Verdict.SEND


def test_the_vehicles_multipliers_come_from_its_row_unless_a_request_is_pending():
    row = VehicleRow(1, "strike", 120.0, None, 89.0, 119.9, v_max_nominal_mps=220.0, sensor_mul=1.0)
    assert fault_target(1, row, {}).k == pytest.approx(0.545, abs=1e-3)
    clamped = row._replace(v_max_mps=89.0)  # k * 220 < 89: v_max sits at v_min, k cannot be read back
    assert fault_target(1, clamped, {}).k is None
    sent = {(1, FaultKind.ACTUATOR): (0.3, None)}  # sent while the row could not tell
    assert fault_target(1, clamped, sent).k == 0.3
    assert fault_target(1, row, sent).k == pytest.approx(0.545, abs=1e-3)  # the row changed since: it wins


# --------------------------------------------------------------------------- in the browser


def _rows(v_max_2: float = 220.0):
    return [VehicleRow(v.id, "strike", 120.0, 0.5, 89.0, v_max_2 if v.id == 2 else 220.0, None,
                       45.0 + v.id / 100, -75.0, 220.0, 1.0) for v in SC.vehicles]


@pytest.fixture(scope="module")
def panel():
    calls: queue.Queue = queue.Queue()
    viewer = MissionViewer(port=0, on_fault=lambda v, k: calls.put(("fault", v, k)),
                           on_sensor_fault=lambda v, m: calls.put(("sensor", v, m)),
                           on_repair=lambda v: calls.put(("repair", v)))
    viewer.start()
    try:
        viewer.set_scene(area_km=SC.area_km, radars_km=SC.radars_km, radar_range_km=2.0, target_km=SC.target_km,
                         bases_km={v.id: v.base for v in SC.vehicles}, vehicle_ids=[v.id for v in SC.vehicles])
        viewer.set_status(mission_time_s=50.0, speedup=10.0, paused=False, team=[1, 2, 3], arrival_t_s=600.0,
                          vehicles=_rows())
        assert viewer.flush(10.0)
        with viewing(viewer.url, ["/radars/sites"], showing="Selected UAV 1", width=1400, height=1000) as browser:
            yield viewer, browser, calls
    finally:
        viewer.stop()


def _click(browser, text: str) -> None:
    from selenium.webdriver.common.by import By

    browser.driver.find_element(By.XPATH, f"//button[normalize-space(.)='{text}']").click()


def _type(browser, label: str, value: str) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    lab = browser.driver.find_element(By.XPATH, f"//label[normalize-space(.)='{label}']")
    box = browser.driver.find_element(By.ID, lab.get_attribute("for"))
    box.send_keys(Keys.CONTROL, "a")
    box.send_keys(value)
    browser.wait_js("return arguments[0].value === arguments[1]", box, value, timeout_s=10)
    time.sleep(0.4)  # the typed value reaches the server before the click


def _wait_text(browser, text: str) -> str:
    return browser.wait_js("const t = document.body.innerText; return t.includes(arguments[0]) ? t : null;", text,
                           timeout_s=15)


def test_browser_selector_rejects_warns_and_says_no_change(panel):
    viewer, browser, calls = panel
    _click(browser, "UAV 2")  # the selector is plain buttons: a click drives it
    text = _wait_text(browser, "Selected UAV 2")
    assert "45.02000° N, 75.00000° W" in text  # the selected vehicle's lat/lon readout
    _type(browser, "Fault: k", "1.7")
    _click(browser, "Inject fault")
    _wait_text(browser, "UAV2: k = 1.7 rejected: k must be in (0, 1]")
    _type(browser, "Fault: k", "0.3")
    _click(browser, "Inject fault")
    assert calls.get(timeout=10) == ("fault", 2, pytest.approx(0.3))  # 1.7 was never sent
    _wait_text(browser, "k * v_max = 66 m/s is below v_min 89 m/s")
    # the vehicle answers: v_max clamped at v_min, so the panel keeps what it sent
    viewer.set_status(mission_time_s=60.0, speedup=10.0, paused=False, team=[1, 3], arrival_t_s=600.0,
                      vehicles=_rows(v_max_2=89.0))
    assert viewer.flush(10.0)
    _click(browser, "Inject fault")
    _wait_text(browser, "UAV2 already has k = 0.300: no change")
    assert any("GUI: UAV2 already has k = 0.300: no change" in e for _, e in viewer.events)
    _type(browser, "Sensor: m", "0.5")
    _click(browser, "Inject sensor fault")
    assert calls.get(timeout=10) == ("sensor", 2, pytest.approx(0.5))
    _click(browser, "Repair")
    assert calls.get(timeout=10) == ("repair", 2)
    _wait_text(browser, "UAV2: repair requested")
    _click(browser, "Repair")  # already repaired (pending): nothing more is sent
    _wait_text(browser, "UAV2 has no fault: no change")
    time.sleep(0.5)
    assert calls.empty()
    assert viewer.panel_text().message.endswith("UAV2 has no fault: no change")
