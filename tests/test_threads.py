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


def _fake_v2(tmp_path, own: str, parent: str = "max 100000"):
    """A cgroup v2 tree ``tmp_path/cg`` with the process in ``/box/job``."""
    (tmp_path / "cg" / "box" / "job").mkdir(parents=True)
    (tmp_path / "cg" / "box" / "cpu.max").write_text(parent + "\n")
    (tmp_path / "cg" / "box" / "job" / "cpu.max").write_text(own + "\n")
    (tmp_path / "proc_cgroup").write_text("0::/box/job\n")
    return tmp_path / "cg", tmp_path / "proc_cgroup"


def test_the_cgroup_v2_quota_caps_the_cores(tmp_path, monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: set(range(8)))
    root, proc = _fake_v2(tmp_path, "150000 100000")
    assert threads.cgroup_cpu_quota(root, proc) == 1.5
    assert threads.available_cores(root, proc) == 1  # 1.5 cores: one thread, not two
    root, proc = _fake_v2(tmp_path / "b", "max 100000")
    assert threads.cgroup_cpu_quota(root, proc) is None
    assert threads.available_cores(root, proc) == 8  # no quota: the affinity
    root, proc = _fake_v2(tmp_path / "c", "max 100000", parent="300000 100000")
    assert threads.available_cores(root, proc) == 3  # a parent's limit holds for its child


def test_the_affinity_caps_the_cores_below_the_quota(tmp_path, monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: {3})
    root, proc = _fake_v2(tmp_path, "400000 100000")
    assert threads.available_cores(root, proc) == 1
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: {0, 1, 2, 3, 4, 5})
    assert threads.available_cores(root, proc) == 4
    monkeypatch.setenv("OMP_NUM_THREADS", "2")  # the user's word wins
    assert threads.available_cores(root, proc) == 2


def test_the_cgroup_v1_quota_caps_the_cores(tmp_path, monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: set(range(16)))
    cpu = tmp_path / "cg" / "cpu,cpuacct" / "docker" / "abc"
    cpu.mkdir(parents=True)
    (cpu / "cpu.cfs_quota_us").write_text("200000\n")
    (cpu / "cpu.cfs_period_us").write_text("100000\n")
    proc = tmp_path / "proc_cgroup"
    proc.write_text("4:memory:/docker/abc\n2:cpu,cpuacct:/docker/abc\n0::/\n")
    assert threads.cgroup_cpu_quota(tmp_path / "cg", proc) == 2.0
    assert threads.available_cores(tmp_path / "cg", proc) == 2
    (cpu / "cpu.cfs_quota_us").write_text("-1\n")
    assert threads.available_cores(tmp_path / "cg", proc) == 16


def test_no_cgroup_files_leave_the_affinity(tmp_path, monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: {0, 1, 2})
    assert threads.cgroup_cpu_quota(tmp_path / "none", tmp_path / "missing") is None
    assert threads.available_cores(tmp_path / "none", tmp_path / "missing") == 3
