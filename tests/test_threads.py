"""A batch's threads: the cores free of other work, never more than one per 128 columns."""

from __future__ import annotations

import subprocess
import sys
import time

import fxst.threads as threads


def test_a_busy_neighbour_takes_a_core(monkeypatch):
    monkeypatch.setattr(threads, "available_cores", lambda: 2)
    monkeypatch.setattr(threads, "busy_elsewhere", lambda: 0)
    assert threads.batch_threads(256) == 2 and threads.batch_threads(1024) == 2
    assert threads.batch_threads(255) == 1 and threads.batch_threads(1) == 1
    monkeypatch.setattr(threads, "busy_elsewhere", lambda: 1)
    assert threads.batch_threads(1024) == 1
    monkeypatch.setattr(threads, "busy_elsewhere", lambda: 5)
    assert threads.batch_threads(1024) == 1  # never fewer than one


def test_busy_elsewhere_sees_a_spinning_process():
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        deadline = time.monotonic() + 10
        seen = 0
        while time.monotonic() < deadline and not seen:
            seen = threads.busy_elsewhere(samples=9)
        assert seen >= 1
    finally:
        hog.kill()
        hog.wait()


def test_fxst_leaves_the_openmp_wait_policy_alone():
    probe = "import os, fxst; print(os.environ.get('OMP_WAIT_POLICY', 'unset'))"
    env = {"PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.stdout.strip() == "unset", out.stderr
