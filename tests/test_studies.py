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
    assert [r[8] for r in rows[:5]] == ["0/1"] * 5               # no false alarm
    assert rows[5][8].startswith("1/1, worst 0.0")               # the zero: declared at once
    assert rows[6][8].startswith("1/1, worst 0.0")               # the bias: at the start vote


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
