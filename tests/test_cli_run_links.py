"""`uavcoord run`: its --help tells the link forms it takes and their defaults, and a form used on
the wrong side (a --listen that does not listen, a --connect that does) is one line, exit 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytestmark = pytest.mark.timeout(60)


def uavcoord(*argv):
    return subprocess.run([sys.executable, "-m", "gcs", *argv], capture_output=True, text=True, timeout=50,
                          env={"COLUMNS": "400", "PATH": ""})


def test_run_help_names_the_four_forms_and_the_defaults():
    text = " ".join(uavcoord("run", "--help").stdout.split())
    text = text[text.index("options:"):]  # the options, not the usage line
    listen = text[text.index("--listen LISTEN"):text.index("--signing-key-file SIGNING_KEY_FILE ")]
    connect = text[text.index("--connect CONNECT"):text.index("--resume REPORT")]
    assert "udpin:HOST:PORT" in listen and "tcpin:HOST:PORT" in listen and "default udpin:0.0.0.0:14550" in listen
    assert "udpout:HOST:PORT" in connect and "tcp:HOST:PORT" in connect and "default: none" in connect
    assert "UDP address to listen on" not in text


@pytest.mark.parametrize("argv,expect", [
    (["--listen", "udpout:127.0.0.1:14550"], "--listen: expected udpin:HOST:PORT or tcpin:HOST:PORT"),
    (["--listen", "tcp:127.0.0.1:5760"], "--listen: expected udpin:HOST:PORT or tcpin:HOST:PORT"),
    (["--connect", "tcpin:127.0.0.1:5760"], "--connect: expected udpout:HOST:PORT or tcp:HOST:PORT"),
    (["--connect", "udpin:127.0.0.1:14551"], "--connect: expected udpout:HOST:PORT or tcp:HOST:PORT"),
])
def test_a_form_on_the_wrong_side_is_one_line_exit_2(argv, expect):
    r = uavcoord("run", "--no-viewer", *argv)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and expect in r.stderr, r.stderr
