"""``fxst reproduce`` on a shortened horizon: every file, every cell, the figures' size."""

from __future__ import annotations

import csv
import json
import struct

import numpy as np
import pytest

from fxst.cli import main
from fxst.reproduce import PAPER_FILES, STUDY_FILES, reproduce
from fxst.reproduce.figures import DPI, FIG_SIZE_IN


def png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "paper"
    summary = reproduce(out, duration_s=1.0, studies_on=True, quick=True, progress=False,
                        log=lambda s: None)
    return out, summary


def test_every_file_written(quick_report):
    out, _ = quick_report
    for name in PAPER_FILES + STUDY_FILES:
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 0, name
    expected = (int(FIG_SIZE_IN[0] * DPI), int(FIG_SIZE_IN[1] * DPI))
    for name in PAPER_FILES + STUDY_FILES:
        if name.endswith(".png") and name != "fig_plants.png":  # one column per robot
            assert png_size(out / name) == expected, name
    # nothing but our files (no temporary files left behind)
    assert sorted(p.name for p in out.iterdir()) == sorted(PAPER_FILES + STUDY_FILES)


def test_table3_complete_and_beside_the_paper(quick_report):
    out, summary = quick_report
    lines = (out / "table3.csv").read_text().splitlines()
    assert lines[0].startswith("# Convergence time: the last time |e_i| >")
    rows = list(csv.DictReader(lines[1:]))
    assert [r["controller"] for r in rows] == ["FixTC", "PID", "FiniteTC"]
    for r in rows:
        for k, v in r.items():
            assert v not in ("", None), (r["controller"], k)
    fix = rows[0]
    assert float(fix["accuracy_rad_paper_j1"]) == 2e-10
    assert float(fix["accuracy_rad_ours_j1"]) < 1e-8
    assert float(fix["accuracy_rad_ours_j2"]) < 1e-8
    md = (out / "table3.md").read_text()
    assert "paper" in md and "FiniteTC" in md


def test_report_and_summary_agree(quick_report):
    out, summary = quick_report
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["runs"]["fixtc"]["accuracy_rad"] == summary["runs"]["fixtc"]["accuracy_rad"]
    report = (out / "REPORT.md").read_text()
    for name in PAPER_FILES:
        if name.endswith(".png"):
            assert f"]({name})" in report
    for section in ("Peak torque", "Energy", "No oscillations", "accuracy floor", "Ablations",
                    "Observer quality", "fixed-time claim", "Step-size study", "Realism"):
        assert section in report, section
    peak = on_disk["disagreements"]["peak_torque"]
    # the law evaluated at t = 0 is the run's first torque
    assert peak["table2"]["u_Nm"][0] == pytest.approx(on_disk["runs"]["fixtc"]
                                                      ["peak_torque_Nm"][0] * -1, rel=1e-9)
    assert on_disk["surface"]["lemma3_bound_s"] > max(on_disk["surface"]["convergence_time_s"])
    assert len(on_disk["studies"]["fixed_time"]["initial_error_norm_rad"]) == 6


def test_refuses_file_and_non_empty_folder(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("x")
    assert main(["reproduce", "--out", str(f), "--no-studies"]) == 2
    assert "is a file" in capsys.readouterr().err
    d = tmp_path / "full"
    d.mkdir()
    (d / "mine.txt").write_text("keep")
    assert main(["reproduce", "--out", str(d), "--no-studies"]) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "full"]
    assert [p.name for p in d.iterdir()] == ["mine.txt"]


def _surface_job(path, scale):
    from fxst.reproduce.figures import fig_surface
    t = np.linspace(0.0, 1.0, 200)
    e = scale * np.exp(-3 * t)[:, None] * np.array([1.0, -1.0, 0.5, -0.5])
    return fig_surface, (t, e, [scale, -scale, scale / 2, -scale / 2], [0.5] * 4, 0.8, path)


def _broken(path):
    raise ValueError(f"no figure at {path.name}")


def test_figures_drawn_in_two_processes_are_the_same_bytes(tmp_path):
    """draw_all's second process writes the same files as drawing all of them here."""
    from fxst.reproduce.figures import draw_all
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    names = [f"f{i}.png" for i in range(4)]
    draw_all([_surface_job(one / n, i + 1.0) for i, n in enumerate(names)], [], processes=1)
    jobs = [_surface_job(two / n, i + 1.0) for i, n in enumerate(names)]
    assert draw_all(jobs[:2], jobs[2:], processes=2) == [two / names[0], two / names[1]]
    for n in names:
        assert (two / n).read_bytes() == (one / n).read_bytes(), n
    assert len({(one / n).read_bytes() for n in names}) == 4  # the jobs did differ


def test_a_figure_failing_in_the_second_process_raises_here(tmp_path):
    """A job that fails in the child is drawn again in this process: its own error, here."""
    from fxst.reproduce.figures import draw_all
    here = [_surface_job(tmp_path / "ok.png", 1.0)]
    with pytest.raises(ValueError, match="no figure at bad.png"):
        draw_all(here, [(_broken, (tmp_path / "bad.png",))], processes=2)
    assert (tmp_path / "ok.png").is_file()
