"""Start PX4 SITL instances (SIH fixed wing) for the tests: one per scenario vehicle, each at its base.

The folder is named by the environment variable ``UAVCOORD_PX4_DIR`` (``.ci/run`` sets it to
``../shared/px4`` where that exists): PX4 v1.15's ``bin/px4``, its ROMFS ``etc/`` and the
README that says how to start it (``start_sih.sh``: ``px4 -d -i I -w RUN/I etc`` with
``PX4_SIM_MODEL=sihsim_airplane PX4_SIMULATOR=sihsim PX4_SIM_SPEED_FACTOR=F``). Each instance
starts from a folder of its own with two files PX4's startup script reads for it
(``etc/init.d-posix/rcS``: "user defined params for instances can be in PATH", "user defined
mavlink streams for instances can be in PATH" -- it sources ``px4-rc.params`` and
``px4-rc.mavlink`` from the PATH, after the airframe's defaults):

- ``px4-rc.params``: ``MAV_SYS_ID`` (the scenario's system id), ``SIH_LOC_LAT0`` /
  ``SIH_LOC_LON0`` (its base: SIH's home, degrees x 1e7), ``SIH_T_MAX`` 12 N (the airframe's
  6 N holds only ~14 m/s at full throttle, under the FW_AIRSPD_MAX of 20 m/s the GCS reads;
  12 N reaches 20 m/s), ``MIS_DIST_1WP`` 0 (PX4 refuses a mission whose first waypoint is
  over 900 m from home; a strike re-planned in flight starts where the vehicle is, km away)
  and ``SDLOG_MODE`` -1 (no on-board log);
- ``px4-rc.mavlink``: the GCS link, sending to the test's GCS port (every instance to the same
  one, told apart by system id, as the README says of 14550), and, if asked, a second link to
  an operator's port (``uavcoord inject``). Nothing else: no onboard links, no SIH display.

PX4's scripts run its commands through ``bin/px4-*`` links to ``px4``; where the folder holds
them as plain files (a copy that lost its symbolic links) they are made again, as links, in the
run folder. Every socket is on 127.0.0.1; instance numbers are chosen free (PX4 holds
``/tmp/px4_lock-I`` while it runs).
"""

from __future__ import annotations

import fcntl
import os
import subprocess
from pathlib import Path

from arduplane_sitl import stop_fleet  # the same for any SITL process: terminate, wait, kill
from gcs.endpoints import free_udp_port
from planner.geodesy import enu_km_to_geodetic

__all__ = ["px4_dir", "start_fleet", "stop_fleet", "THRUST_N", "console_notes"]

THRUST_N = 12.0  # SIH_T_MAX set at start
FIRST_INSTANCE = 40  # instance numbers tried from here


def px4_dir() -> Path | None:
    p = os.environ.get("UAVCOORD_PX4_DIR")
    return Path(p) if p and (Path(p) / "bin" / "px4").is_file() else None


def _command_links(root: Path, folder: Path) -> Path:
    """A folder whose ``px4`` and ``px4-*`` run PX4: its own ``bin`` if those are links, else new links."""
    bin_dir = root / "bin"
    if os.access(bin_dir / "px4-param", os.X_OK):
        return bin_dir
    links = folder / "px4-bin"
    links.mkdir(parents=True, exist_ok=True)
    for f in bin_dir.iterdir():
        target = links / f.name
        if not target.exists():
            target.symlink_to(f.resolve() if f.name in ("px4", "px4-alias.sh") else Path("px4"))
    return links


def _free_instance(start: int) -> int:
    """An instance number no PX4 runs as now (its lock file is not held)."""
    for i in range(start, start + 200):
        path = Path(f"/tmp/px4_lock-{i}")
        with open(path, "a") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue
            fcntl.flock(f, fcntl.LOCK_UN)
            return i
    raise RuntimeError(f"no free PX4 instance number in {start}..{start + 199}")


def _rc_files(conf: Path, *, sysid: int, lat_deg: float, lon_deg: float, gcs_port: int,
              operator_port: int | None) -> None:
    conf.mkdir(parents=True, exist_ok=True)
    (conf / "px4-rc.params").write_text(
        f"param set MAV_SYS_ID {sysid}\n"
        f"param set SIH_LOC_LAT0 {int(round(lat_deg * 1e7))}\n"
        f"param set SIH_LOC_LON0 {int(round(lon_deg * 1e7))}\n"
        f"param set SIH_T_MAX {THRUST_N:g}\n"
        "param set MIS_DIST_1WP 0\n"
        "param set SDLOG_MODE -1\n")  # no on-board log: ~230 MB per vehicle and run; the .tlog is the record
    links = [f"mavlink start -x -u {free_udp_port()} -r 4000000 -f -o {gcs_port}\n"]
    if operator_port is not None:
        links.append(f"mavlink start -u {free_udp_port()} -r 20000 -o {operator_port}\n")  # light: an operator's tool
    (conf / "px4-rc.mavlink").write_text("".join(links))


def start_fleet(scenario, gcs_port: int, folder: Path, *, speed_factor: float = 10.0,
                operator_port: int | None = None) -> list[subprocess.Popen]:
    """One PX4 per vehicle of ``scenario``, at its base, sending to 127.0.0.1:``gcs_port``."""
    root = px4_dir()
    links = _command_links(root, folder)
    procs, instance = [], FIRST_INSTANCE
    for v in scenario.vehicles:
        lat, lon, _ = enu_km_to_geodetic(scenario.origin, [v.base_km])
        instance = _free_instance(instance)
        run = folder / f"uav{v.id}"
        _rc_files(run / "rc", sysid=v.sysid, lat_deg=float(lat[0]), lon_deg=float(lon[0]), gcs_port=gcs_port,
                  operator_port=operator_port)
        env = dict(os.environ, PATH=f"{run / 'rc'}:{links}:{os.environ.get('PATH', '')}",
                   PX4_SIM_MODEL="sihsim_airplane", PX4_SIMULATOR="sihsim", PX4_SIM_SPEED_FACTOR=f"{speed_factor:g}")
        log = open(run / "px4.log", "w")
        procs.append(subprocess.Popen([str(links / "px4"), "-d", "-i", str(instance), "-w", str(run / "state"),
                                       str(root / "etc")], env=env, stdin=subprocess.DEVNULL, stdout=log,
                                      stderr=subprocess.STDOUT))
        log.close()
        instance += 1
    return procs


def console_notes(folder: Path, lines: int = 12) -> str:
    """The last warnings, errors and commander/navigator lines of each instance's console (its
    ``px4.log`` in ``folder``), for the message of a failed test."""
    out = []
    for log in sorted(folder.glob("uav*/px4.log")):
        kept = [line.rstrip() for line in log.read_text(errors="replace").splitlines()
                if line.startswith(("WARN", "ERROR")) or "[commander]" in line or "[navigator]" in line]
        out.append(f"-- {log.parent.name} --\n" + "\n".join(kept[-lines:]))
    return "\n".join(out)
