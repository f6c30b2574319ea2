"""Ctrl-C while a long analysis runs: the call raises KeyboardInterrupt within a
fraction of a second (the computation runs on a worker thread and the caller waits
with the GIL released, checking for signals every 50 ms), the sweep stops at its next
speed instead of keeping the library's threads busy, and the next call runs at once."""

import signal
import subprocess
import sys
import time

from conftest import ROOT

SCRIPT = r"""
import signal, sys, time
# Python installs its KeyboardInterrupt handler only where SIGINT was not ignored at
# start, and a shell starting a job in the background (`.ci/run &`) ignores it for
# the job's children: install it here, as an interactive session has it.
signal.signal(signal.SIGINT, signal.default_int_handler)
import geared_rotor_monitor as grm
m = grm.Model.from_file("config/double_helical_rig_fine.yaml")
print("ready", flush=True)
t0 = time.monotonic()
try:
    m.campbell(0, 10000, 4001, solver="dense")
    print("finished", flush=True)
except KeyboardInterrupt:
    print(f"interrupted {time.monotonic():.6f}", flush=True)
# The interpreter is still usable, and so is the library: not queued behind the sweep.
n = len(m.modal(1000, modes=4).modes)
print(f"after {n} {time.monotonic():.6f}", flush=True)
"""


def test_sigint_interrupts_a_long_campbell_promptly():
    p = subprocess.Popen([sys.executable, "-c", SCRIPT], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(1.5)  # well inside the sweep (a dense 4001-speed Campbell of 252 DOF)
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    try:
        out, err = p.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        # Not left running: the sweep would hold both cores for minutes.
        p.kill()
        p.communicate()
        raise
    assert p.returncode == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("interrupted"), out
    # time.monotonic is one clock for all processes on Linux (CLOCK_MONOTONIC).
    delay = float(lines[0].split()[1]) - sent
    # The sweep alone takes minutes; a generous bound keeps a loaded machine from failing it.
    assert delay < 2.0, f"KeyboardInterrupt {delay:.3f} s after SIGINT"
    after = lines[1].split()
    assert after[:2] == ["after", "4"], out
    # One speed step of the sweep (a dense solve) and a 4-mode solve: seconds at most,
    # where the abandoned sweep would have held the threads for minutes.
    assert float(after[2]) - sent < 20.0, out
