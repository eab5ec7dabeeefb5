"""``fxst tune --storage URL`` on a real PostgreSQL server: two ``fxst tune`` processes (as on two
machines: each its own ``--out``) share one study — no trial lost, none repeated — and a
database that cannot be opened is one line, exit 2.

The server is started by the fixture (Debian's ``postgresql`` package: ``initdb`` and
``pg_ctl`` run as the ``postgres`` user when the tests run as root, since ``initdb`` refuses
root), on a unix socket in a temporary folder and a free port, and stopped after. Skipped where
the binaries or ``psycopg`` (``pip install 'fxst[postgres]'``) are absent.
"""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from fxst.cli import main

ROOT = Path(__file__).resolve().parents[1]
BIN = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
TINY = ["--controller", "stsmc", "--duration", "0.1", "--train-count", "4", "--heldout-count",
        "4", "--train-conditions", "1:1", "--heldout-conditions", "2:2"]


def _as_server_user(cmd: list[str]) -> list[str]:
    if os.geteuid() != 0:
        return cmd
    return ["runuser", "-u", "postgres", "--", *cmd]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def postgres_url() -> Iterator[str]:
    if not BIN:
        pytest.skip("PostgreSQL server binaries absent (/usr/lib/postgresql/*/bin/initdb; "
                    "Debian: apt-get install postgresql)")
    pytest.importorskip("psycopg", reason="psycopg 3 absent (pip install 'fxst[postgres]')")
    if os.geteuid() == 0 and shutil.which("runuser") is None:
        pytest.skip("running as root without runuser: initdb refuses root")
    bindir = Path(BIN[-1]).parent
    tmp = Path(tempfile.mkdtemp(prefix="fxst-pg-"))
    data, sock = tmp / "data", tmp / "sock"
    sock.mkdir()
    os.chmod(tmp, 0o755)
    if os.geteuid() == 0:
        shutil.chown(tmp, "postgres")
        shutil.chown(sock, "postgres")
    port = _free_port()
    started = False

    def run(cmd: list[str]) -> None:
        subprocess.run(_as_server_user(cmd), check=True, capture_output=True, timeout=120)

    try:
        run([str(bindir / "initdb"), "-D", str(data), "-U", "fxst", "--auth=trust",
             "--no-sync", "-E", "UTF8"])
        run([str(bindir / "pg_ctl"), "-D", str(data), "-l", str(tmp / "server.log"), "-w",
             "-t", "60", "-o", f"-k {sock} -p {port} -c listen_addresses='' -c fsync=off",
             "start"])
        started = True
        run([str(bindir / "createdb"), "-h", str(sock), "-p", str(port), "-U", "fxst",
             "fxst"])
        yield f"postgresql+psycopg://fxst@/fxst?host={sock}&port={port}"
    finally:
        if started:
            subprocess.run(_as_server_user([str(bindir / "pg_ctl"), "-D", str(data), "-m",
                                            "fast", "-w", "-t", "60", "stop"]),
                           capture_output=True, timeout=120)
        shutil.rmtree(tmp, ignore_errors=True)


def _tune(out: Path, url: str, trials: int) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT),
                                                       os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, "-c", "import sys; from fxst.cli import main; "
                             "sys.exit(main())", "tune", *TINY, "--trials", str(trials),
                             "--storage", url, "--out", str(out)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_two_processes_share_one_study(postgres_url, tmp_path):
    import json

    import optuna

    from fxst.tune import TuneConfig

    trials = 8
    procs = [_tune(tmp_path / f"machine{i}", postgres_url, trials) for i in (1, 2)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (_, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err
    configs = [TuneConfig.from_dict(json.loads((tmp_path / f"machine{i}" / "tune.json")
                                               .read_text())) for i in (1, 2)]
    assert configs[0].study_name() == configs[1].study_name() != "fxst-tune"
    study = optuna.load_study(study_name=configs[0].study_name(), storage=postgres_url)
    ts = study.get_trials(deepcopy=False)
    done = [t for t in ts if t.state.name in ("COMPLETE", "PRUNED")]
    assert len(done) == trials  # none lost; the surplus asked at the end are FAIL, never run
    assert all(t.user_attrs.get("surplus") for t in ts if t.state.name == "FAIL")
    assert not [t for t in ts if t.state.name == "RUNNING"]
    params = [tuple(sorted(t.params.items())) for t in done]
    assert len(set(params)) == trials  # none repeated
    pids = {t.user_attrs["pid"] for t in done}
    assert pids == {p.pid for p in procs}  # both processes ran trials of the one study
    for i in (1, 2):
        assert (tmp_path / f"machine{i}" / "tuned.json").is_file()
        assert not (tmp_path / f"machine{i}" / "study.db").exists()


def test_a_database_that_cannot_be_opened_is_one_line(postgres_url, tmp_path, capsys):
    bad = postgres_url.replace("/fxst?", "/no_such_db?")
    code = main(["tune", *TINY, "--trials", "1", "--storage", bad, "--out",
                 str(tmp_path / "x")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "cannot open the database" in err[0], err
    assert not (tmp_path / "x").exists()
