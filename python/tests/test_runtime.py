"""The GIL is released while an analysis runs, and Ctrl-C interrupts it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

import stallflutter as sf


def test_a_python_thread_keeps_running_during_an_analysis():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.005)

    t = threading.Thread(target=count)
    t.start()
    try:
        start = time.perf_counter()
        # A fine flutter sweep: seconds of eigen solves (the classical HB branch now takes
        # a fraction of a second).
        sf.flutter(sf.Case.builtin(), speeds=(1, 45, 0.05))
        end = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if start < x < end]
    assert end - start > 0.3, "the analysis is too short to show anything"
    # With the GIL held the thread would not tick at all during the analysis; released, it
    # ticks about every 5 ms. Require a third of that rate.
    assert len(during) > (end - start) / 0.005 / 3, (len(during), end - start)


_INTERRUPTED = textwrap.dedent("""
    import json, resource, signal, sys, time
    import stallflutter as sf
    # Python's own Ctrl-C handler, also where the parent left SIGINT ignored (a job started
    # in the background by a non-interactive shell inherits SIG_IGN, and Python then
    # installs no handler): the test is of what a user at a terminal gets.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    counts = []
    call = {call}
    print("started", flush=True)
    t0 = time.perf_counter()
    try:
        call()
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        # What the process computes after the interrupt: the analysis' own thread must have
        # stopped, so one second of sleep costs (almost) no CPU time.
        cpu0 = resource.getrusage(resource.RUSAGE_SELF)
        n0 = len(counts)
        time.sleep(1.0)
        cpu1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        print(json.dumps({{"cpu_after_s": cpu, "reports": n0}}), flush=True)
        sys.exit(3)
    print("finished", flush=True)
""")

LONG_ANALYSES = {
    # Minutes each at these sizes; the interrupt comes 1.5 s in.
    "march": "lambda: sf.march(sf.Case.builtin(), speeds=(32, 38, 0.25), "
             "progress=lambda d, t: counts.append(d))",
    "flutter": "lambda: sf.flutter(sf.Case.builtin(), speeds=(1, 45, 0.002), "
               "progress=lambda d, t: counts.append(d))",
    "calibrate": "lambda: sf.calibrate(sf.Case.builtin(), "
                 "progress=lambda d, t: counts.append(d))",
}


@pytest.mark.parametrize("name", sorted(LONG_ANALYSES))
def test_ctrl_c_stops_the_running_analysis_within_a_second(name):
    code = _INTERRUPTED.format(call=LONG_ANALYSES[name])
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "started"
        time.sleep(1.5)  # inside the analysis
        sent = time.perf_counter()
        p.send_signal(signal.SIGINT)
        first = p.stdout.readline()
        took = time.perf_counter() - sent
        line = p.stdout.readline()
        rc = p.wait(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 3, first + line + p.stdout.read()
    assert first.strip() == "interrupted", first
    report = json.loads(line)
    # KeyboardInterrupt within a second of the signal, and the Rust side stopped: no CPU
    # spent after it by a thread left running (a running analysis keeps at least one core
    # busy: ~1 s of CPU in the second measured; before the cancel flag it did).
    assert took < 1.0, (took, report)
    assert report["cpu_after_s"] < 0.1, report
    if name != "calibrate":  # its first candidates may not have finished in 1.5 s
        assert report["reports"] > 0, "the analysis was not running"


def test_every_long_analysis_reports_progress_to_a_callable():
    case = sf.Case.builtin()
    for name, call in {
        "static": lambda p: sf.static(case, speeds=(1, 10, 1), progress=p),
        "flutter": lambda p: sf.flutter(case, speeds=(30, 36, 0.5), progress=p),
        "hb": lambda p: sf.hb(case, speeds=(30, 37), progress=p),
        "history": lambda p: sf.history(case, speed=34.0, duration=2.0, progress=p),
    }.items():
        seen = []
        result = call(lambda done, total: seen.append((done, total)))
        assert seen, name
        assert all(0 <= d <= t for d, t in seen), (name, seen)
        if name == "static":
            # One report per speed before it is solved (10 speeds); the callback sees the
            # counts when they change, at most every 50 ms.
            assert seen[-1][1] == len(result.points) == 10, seen
