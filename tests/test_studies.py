"""The study scripts run end to end on a small case and write what they claim."""

import os
import signal
import subprocess
import sys
import time

from dcee_abs.experiments import reliability


def test_the_fault_matrix_writes_one_row_per_case(tmp_path, monkeypatch):
    monkeypatch.setattr(reliability, "FAULTS", ("zero:omega_r@0.3", "bias:U:+10%@0"))
    monkeypatch.setattr(reliability, "FAULT_ROADS", ("dry",))
    monkeypatch.setattr(reliability, "CLEAN_ROADS", ("dry",))
    out = tmp_path / "r.md"
    assert reliability.main(["--out", str(out), "--seeds", "1", "--controllers", "bisection",
                             "--workers", "1"]) == 0
    text = out.read_text()
    assert "python -m dcee_abs.experiments.reliability --seeds 1" in text
    rows = [line.split(" | ") for line in text.splitlines() if line.startswith("| bisection")]
    assert [r[1] for r in rows] == ["none", "none", "toothed wheel sensors",
                                    "toothed wheel sensors", "no body-speed sensor",
                                    "zero:omega_r@0.3", "bias:U:+10%@0"]
    assert all(r[4] == "1/1" for r in rows)                     # every run stopped
    assert [r[9] for r in rows[:5]] == ["0/1"] * 5               # no false alarm
    assert rows[5][9].startswith("1/1, worst 0.0")               # the zero: declared at once
    assert rows[6][9].startswith("1/1, worst 0.0")               # the bias: at the start vote
    # the brake's bound: for the hydraulic rows only, longer than the ideal car's
    assert [r[2] for r in rows[:4]] == ["ideal", "hydraulic", "ideal", "hydraulic"]
    for r in rows:
        if r[2] == "hydraulic":
            assert 1.0 <= float(r[6]) < float(r[5])
        else:
            assert r[6] == "-"


def test_the_fault_matrix_runs_one_brake_alone(tmp_path, monkeypatch):
    monkeypatch.setattr(reliability, "FAULTS", ("zero:omega_r@0.3",))
    monkeypatch.setattr(reliability, "FAULT_ROADS", ("dry",))
    monkeypatch.setattr(reliability, "CLEAN_ROADS", ("dry",))
    out = tmp_path / "h.md"
    assert reliability.main(["--out", str(out), "--seeds", "1", "--controllers", "bisection",
                             "--workers", "1", "--brake", "hydraulic"]) == 0
    text = out.read_text()
    assert "--controllers bisection --brake hydraulic`" in text
    assert "3 runs" in text          # the two hydraulic rows and the ideal run they are over
    rows = [line.split(" | ") for line in text.splitlines() if line.startswith("| bisection")]
    # the ideal fault-free row the others are over, then the hydraulic rows alone
    assert [(r[1], r[2]) for r in rows] == [("none", "ideal"), ("none", "hydraulic"),
                                            ("toothed wheel sensors", "hydraulic")]
    assert all(r[7] != "-" for r in rows[1:])


def test_the_robustness_study_lists_every_run_that_does_not_stop():
    from dcee_abs.experiments.robustness import unstopped_lines
    rs = [("world", "20,1.9,0.08,-7", 20.0), ("paper", "dry", 20.0)]
    run = {"stopped": True, "longest": 0.0, "released": 0.0}
    got = {(c, road, seed): dict(run) for c in ("oracle", "dcee", "csp") for road in rs
           for seed in range(2)}
    assert unstopped_lines(got, ["oracle", "dcee", "csp"], rs, 2) == []
    got[("dcee", rs[0], 1)] = {"stopped": False, "longest": 0.02, "released": 0.61}
    got[("csp", rs[1], 0)] = {"stopped": False, "longest": 0.0, "released": 0.0}
    text = "\n".join(unstopped_lines(got, ["oracle", "dcee", "csp"], rs, 2))
    assert "| dcee | 20,1.9,0.08,-7 | 20 | 1 | 0.020 | 0.61 |" in text
    assert "| csp | dry | 20 | 0 |" in text and text.count("\n| ") == 3   # the header and the 2 runs


def test_the_robustness_study_tables_the_groups_and_the_papers_roads(tmp_path, monkeypatch):
    from dcee_abs.experiments import robustness
    rs = [("change", "dry->wet@0.5s", 8.0), ("paper", "dry", 8.0), ("paper", "wet", 8.0)]
    monkeypatch.setattr(robustness, "_all_roads", lambda n_world, n_ice: rs)
    out = tmp_path / "rb.md"
    assert robustness.main(["--out", str(out), "--world", "0", "--ice", "0", "--seeds", "2",
                            "--controllers", "csp", "--workers", "1"]) == 0
    text = out.read_text()
    assert "--world 0 --ice 0 --seeds 2 --controllers csp" in text
    groups = [line.split(" | ")[1] for line in text.splitlines() if line.startswith("| csp |")]
    assert groups == ["change", "paper", "all"]                # no empty world or ice rows
    paper = [line for line in text.splitlines() if line.startswith("| dry |")]
    assert len(paper) == 1 and " / " in paper[0] and "lock 0.000 s" in paper[0]
    import csv
    with open(tmp_path / "rb.runs.csv", newline="") as f:         # every run, one row each
        runs = list(csv.DictReader(f))
    assert list(runs[0])[:8] == ["controller", "group", "road", "v0", "seed", "stopped",
                                 "distance_m", "over_oracle"]
    assert len(runs) == 3 * 2 * 2
    dry = [r for r in runs if (r["controller"], r["road"], r["seed"]) == ("csp", "dry", "1")]
    assert len(dry) == 1 and dry[0]["stopped"] == "true" and dry[0]["v0"] == "8"
    assert [dry[0][k] for k in "BCDE"] == ["5", "1.4601", "1.3", "-10.3522"]
    assert 1.0 < float(dry[0]["over_oracle"]) < 1.5             # over the oracle's distance
    change = [r for r in runs if r["controller"] == "oracle" and r["group"] == "change"]
    assert len(change) == 2 and all(r["over_oracle"] == "1.00000" and r["B"] == "" and
                                    r["peak_slip"] == "" for r in change)
    # one group only: its roads alone, and the command says so
    assert robustness.main(["--out", str(out), "--world", "0", "--ice", "0", "--seeds", "1",
                            "--controllers", "csp", "--workers", "1", "--groups", "change"]) == 0
    text = out.read_text()
    assert "--controllers csp --groups change`" in text
    assert "8 changes (ice = " in text                          # what ran, said
    assert "world surfaces" not in text and "the paper's four roads" not in text
    assert [line.split(" | ")[1] for line in text.splitlines()
            if line.startswith("| csp |")] == ["change", "all"]
    assert "The paper's roads" not in text


def test_ctrl_c_in_a_study_stops_every_worker_with_one_message(tmp_path):
    """Ctrl-C reaches the whole process group: the workers leave it to the main
    process, which stops them at once (not after the queued runs) and is the only
    one to report it."""
    script = ("import time\nfrom dcee_abs.experiments.common import run_parallel\n"
              "print('started', flush=True)\nrun_parallel(time.sleep, [30.0] * 4, 2)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.stdout.readline().strip() == "started"
    time.sleep(2.0)                                  # the two workers are sleeping now
    t0 = time.time()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert time.time() - t0 < 10.0                   # not after the four 30 s runs
    assert proc.returncode != 0 and err.count("Traceback") == 1, err
    assert "KeyboardInterrupt" in err


def test_a_study_cell_says_the_longest_lock_and_when_not_every_run_stopped():
    from dcee_abs.experiments.common import run_cell
    assert run_cell("1.031 / 1.020", 0.0123, 6, 6) == "1.031 / 1.020, lock 0.012 s"
    assert run_cell("1.5 / 1.2", 0.2, 5, 6) == "1.5 / 1.2, lock 0.200 s, 5/6 stopped"


def _runs_file(path, rows):
    import csv
    head = ["controller", "group", "road", "v0", "seed", "stopped", "distance_m",
            "over_oracle", "wheel_lock_longest_s", "torque_zero_share", "B", "C", "D", "E",
            "peak_slip"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(head)
        w.writerows(rows)


def test_where_tables_each_controller_by_bands_of_the_curve(tmp_path):
    from dcee_abs.experiments import where

    def run(c, C, D, slip, over, lock=0.0, stopped=True, group="world", seed=0):
        return [c, group, f"10,{C},{D},0", 20, seed, "true" if stopped else "false",
                "30.0" if stopped else "", f"{over:.5f}" if stopped else "", lock, 0.0,
                10, C, D, 0, slip]

    rows = [run("oracle", 1.3, 0.9, 0.12, 1.0), run("dcee", 1.3, 0.9, 0.12, 1.02),
            run("dcee", 1.3, 0.9, 0.12, 1.04, seed=1), run("dcee", 1.9, 0.1, 0.03, 1.30),
            run("dcee", 1.9, 0.1, 0.03, 0, lock=0.25, stopped=False, seed=1),
            run("csp", 1.7, 0.5, 0.05, 1.10, lock=0.15),
            run("csp", 1.2, 0.5, 0.05, 1.50, group="ice"),         # not a world run
            ["dcee", "change", "dry->wet@1s", 20, 0, "true", "30", "1.1", 0, 0, *[""] * 5]]
    runs = tmp_path / "r.runs.csv"
    _runs_file(runs, rows)
    out = tmp_path / "w.md"
    assert where.main([str(runs), "--out", str(out)]) == 0
    text = out.read_text()
    assert f"`python -m dcee_abs.experiments.where {runs}`" in text
    assert text.index("## dcee") < text.index("## csp") and "## oracle" not in text
    dcee = text[text.index("## dcee"):text.index("## csp")]
    # C: the two broad runs in < 1.4 (median 1.03), the sharp pair in >= 1.8 (one stopped)
    assert "| < 1.4 | 2 | 2/2 | 1.0300 | 1.0390 | 1.0400 | 0.000 | 0 |" in dcee
    assert "| >= 1.8 | 2 | 1/2 | 1.3000 | 1.3000 | 1.3000 | 0.250 | 1 |" in dcee
    assert "| < 0.15 | 2 | 1/2 |" in dcee and "| < 0.035 | 2 | 1/2 |" in dcee
    csp = text[text.index("## csp"):]
    assert "| 1.6 - 1.8 | 1 | 1/1 | 1.1000 | 1.1000 | 1.1000 | 0.150 | 1 |" in csp
    assert "1.5000" not in csp                               # the ice run is not a world run
    assert "| dcee | 10,1.9,0.1,0 | 20 | 1 | 0.250 |" in text    # the run that did not stop
    assert out.with_suffix(".png").stat().st_size > 0
    # the ice group on its own
    assert where.main([str(runs), "--out", str(out), "--groups", "ice"]) == 0
    assert "| < 1.4 | 1 | 1/1 | 1.5000 |" in out.read_text()


def test_where_refuses_a_file_it_cannot_read_in_one_line(tmp_path):
    import pytest

    from dcee_abs.experiments import where
    bad = tmp_path / "bad.csv"
    bad.write_text("controller,group\noracle,world\n")
    for argv, said in (([str(tmp_path / "none.csv")], "not found"),
                       ([str(bad)], "has no column 'road'")):
        proc = subprocess.run([sys.executable, "-m", "dcee_abs.experiments.where", *argv,
                               "--out", str(tmp_path / "o.md")], capture_output=True, text=True)
        assert proc.returncode == 2 and said in proc.stderr and "Traceback" not in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1
    _runs_file(bad, [["dcee", "world", "r", 20, 0, "true", "3", "x", 0, 0, 1, 1, 1, 1, 0.1]])
    with pytest.raises(where.RunsFileError, match="line 2"):
        where.read_runs(bad)
    assert not (tmp_path / "o.md").exists()                  # nothing half-written


def test_the_robustness_study_plots_every_controller_on_the_world(tmp_path, monkeypatch):
    from dcee_abs.experiments import robustness, where
    rs = [("world", "10,1.5,0.6,0", 8.0)]
    monkeypatch.setattr(robustness, "_all_roads", lambda n_world, n_ice: rs)
    out = tmp_path / "rb.md"
    assert robustness.main(["--out", str(out), "--world", "1", "--ice", "0", "--seeds", "1",
                            "--controllers", "csp", "bisection", "--workers", "1"]) == 0
    runs = where.read_runs(out.with_suffix(".runs.csv"))
    assert [r["controller"] for r in runs] == ["csp", "bisection"]
    assert out.with_suffix(".png").stat().st_size > 0


def test_a_journal_keeps_each_run_and_a_resume_takes_them_from_it(tmp_path, monkeypatch):
    import pytest

    import dcee_abs
    from dcee_abs import InputError
    from dcee_abs.experiments.common import Journal, run_parallel
    jobs = [-1.0, -2.0, -3.0, -4.0]
    path = tmp_path / "s.journal.jsonl"
    j = Journal(path, "test", jobs)
    j.write(-2.0, "held")                         # as if done by an earlier start
    j.write(-4.0, "held")
    j.close(remove=False)
    with open(path, "a") as f:
        f.write('["-1.0", "cut sh')                # the process killed mid-line
    j = Journal(path, "test", jobs)
    assert j.results == {"-2.0": "held", "-4.0": "held"}
    got, _ = run_parallel(abs, jobs, 1, j)
    assert got == [(-1.0, 1.0), (-2.0, "held"), (-3.0, 3.0), (-4.0, "held")]
    assert j.written == 2
    j.close(remove=False)
    assert len(Journal(path, "test", jobs).results) == 4
    with pytest.raises(InputError, match="another list of runs"):
        Journal(path, "test", jobs[:3])
    monkeypatch.setattr(dcee_abs, "__version__", "0.0.1")
    with pytest.raises(InputError, match="another version"):
        Journal(path, "test", jobs)
    monkeypatch.undo()
    j = Journal(path, "test", jobs)
    j.close()
    assert not path.exists()


def test_the_robustness_study_brakes_through_the_brake_it_is_given(tmp_path, monkeypatch):
    """``--actuator hydraulic``: every run through SPEC 12's preset, named in the report's
    command line; the distances are not the ideal brake's; a bad brake is one line."""
    import pytest
    from dcee_abs.experiments import robustness
    rs = [("paper", "dry", 8.0)]
    monkeypatch.setattr(robustness, "_all_roads", lambda n_world, n_ice: rs)
    runs = {}
    for brake in ("ideal", "hydraulic"):
        out = tmp_path / f"{brake}.md"
        assert robustness.main(["--out", str(out), "--world", "0", "--ice", "0", "--seeds", "1",
                                "--controllers", "csp", "--workers", "1",
                                "--actuator", brake]) == 0
        text = out.read_text()
        assert ("--actuator hydraulic:tau=0.01,dead=0.002,rate=30000`" in text) == (
            brake == "hydraulic")
        assert f"the brake: {'ideal' if brake == 'ideal' else 'hydraulic:tau=0.01'}" in text
        runs[brake] = out.with_suffix(".runs.csv").read_text().splitlines()[1:]
    assert runs["ideal"] != runs["hydraulic"]
    with pytest.raises(SystemExit) as e:
        robustness.main(["--out", str(tmp_path / "x.md"), "--actuator", "pneumatic"])
    assert e.value.code == 2


def test_the_robustness_study_goes_on_from_its_journal(tmp_path, monkeypatch):
    from dcee_abs.experiments import robustness
    from dcee_abs.experiments.common import Journal
    rs = [("paper", "dry", 8.0)]
    monkeypatch.setattr(robustness, "_all_roads", lambda n_world, n_ice: rs)
    out = tmp_path / "rb.md"
    jobs = [(c, road, seed) for road in rs for seed in range(2) for c in ("oracle", "csp")]
    j = Journal(out.with_suffix(".journal.jsonl"), "robustness", jobs)
    j.write(jobs[3], {"distance": 99.5, "ratio": 9.0, "longest": 0.0, "lock": 0.0,
                      "stopped": True, "released": 0.0})
    j.close(remove=False)
    argv = ["--out", str(out), "--world", "0", "--ice", "0", "--seeds", "2",
            "--controllers", "csp", "--workers", "1"]
    assert robustness.main(argv) == 0
    text = out.read_text()
    assert "4 runs, " in text and "(1 of them from the journal of an earlier start" in text
    assert [line for line in text.splitlines() if line.startswith("| dry |")][0].endswith(
        " / 9.0000, lock 0.000 s |")                             # seed 1's ratio, from the journal
    runs = out.with_suffix(".runs.csv").read_text().splitlines()
    assert [r for r in runs if r.startswith("csp,paper,dry,8,1,")][0].split(",")[6] == "99.500"
    assert not out.with_suffix(".journal.jsonl").exists()      # removed once written
    # a journal of another campaign in the way: one line, exit 2
    Journal(out.with_suffix(".journal.jsonl"), "robustness", jobs[:2]).close(remove=False)
    import pytest
    with pytest.raises(SystemExit) as e:
        robustness.main(argv)
    assert e.value.code == 2


def test_a_resumed_robustness_study_writes_the_uninterrupted_ones_runs_byte_for_byte(
        tmp_path, monkeypatch):
    from dcee_abs.experiments import robustness
    from dcee_abs.experiments.common import Journal, run_parallel
    rs = [("paper", "dry", 8.0), ("paper", "wet", 8.0)]
    monkeypatch.setattr(robustness, "_all_roads", lambda n_world, n_ice: rs)
    argv = ["--world", "0", "--ice", "0", "--seeds", "1", "--controllers", "bisection",
            "--workers", "1"]
    whole, part = tmp_path / "whole.md", tmp_path / "part.md"
    assert robustness.main(["--out", str(whole), *argv]) == 0
    jobs = [(c, road, 0) for road in rs for c in ("oracle", "bisection")]
    j = Journal(part.with_suffix(".journal.jsonl"), "robustness", jobs)
    for job, res in run_parallel(robustness._one, jobs[:3], 1, None)[0]:
        j.write(job, res)                                       # three runs, then "killed"
    j.close(remove=False)
    assert robustness.main(["--out", str(part), *argv]) == 0
    assert (part.with_suffix(".runs.csv").read_bytes()
            == whole.with_suffix(".runs.csv").read_bytes())


def test_reports_say_one_worker_in_the_singular():
    from dcee_abs.experiments.common import workers_text
    assert workers_text(1) == "1 worker" and workers_text(2) == "2 workers"


def test_dcee_plus_settle_is_now_dcee_and_minus_settle_the_old_defaults():
    from dcee_abs.experiments.robustness import VARIANTS, _controller as controller
    assert controller("dcee+settle").describe() == controller("dcee").describe()
    old = controller("dcee-settle")
    assert old.settled is None and "settled" not in old.describe()
    assert VARIANTS["dcee-settle"][1] == {"settle_time": None}


def test_a_study_refuses_an_unknown_controller_label_in_one_line_before_any_run(
        tmp_path, capsys):
    import pytest
    from dcee_abs.experiments import four_wheel, reliability, robustness
    for study in (robustness, reliability, four_wheel):
        out = tmp_path / f"{study.__name__}.md"
        with pytest.raises(SystemExit) as e:
            study.main(["--out", str(out), "--seeds", "1", "--controllers", "dcee", "dcee+nope"])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert "--controllers dcee+nope: unknown controller 'dcee+nope'" in err[-1]
        assert not out.exists() and not out.with_suffix(".journal.jsonl").exists()
    # the message names the study's labels: the fault matrix's own and the robustness
    # study's, which it takes (one definition of each)
    with pytest.raises(SystemExit):
        reliability.main(["--out", str(tmp_path / "r.md"), "--controllers", "dcee+nope"])
    err = capsys.readouterr().err
    assert "dcee-untold" in err and "dcee+edge" in err and "dcee-raise" in err
    assert reliability.VARIANTS["dcee+edge"] is robustness.VARIANTS["dcee+edge"]
