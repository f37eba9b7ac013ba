"""dcee-abs sweep: local processes, a Dask LocalCluster, resume, bad campaign files."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from dcee_abs.cli import RUN_JSON_KEYS, main

pd = pytest.importorskip("pandas")

CAMPAIGN = """
controllers = ["oracle", "none"]
surfaces = ["dry", "wet->snow@0.2s", "8,1.5,0.9,-1"]
speeds = [2.5, 3.5]
seeds = [0, 1]
"""
TIMING = ["controller_step_us_median", "controller_step_us_p99"]


def _rows(out):
    frame = pd.read_parquet(out / "runs.parquet")
    return frame.drop(columns=[c for c in frame.columns if c in TIMING or "step_us" in c])


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    path = tmp_path_factory.mktemp("camp") / "c.toml"
    path.write_text(CAMPAIGN)
    return path


@pytest.fixture(scope="module")
def local(campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    assert main(["sweep", str(campaign), "--out", str(out), "--workers", "2"]) == 0
    return out


def test_local_sweep_rows(local):
    rows = pd.read_parquet(local / "runs.parquet")
    assert len(rows) == 2 * 3 * 2 * 2
    assert set(RUN_JSON_KEYS) <= set(rows.columns)
    assert {"cell_controller", "cell_surface", "cell_speed_mps", "cell_seed"} <= set(rows.columns)
    # A row is what `dcee-abs run` gives for the same cell.
    r = rows[(rows.cell_controller == "none") & (rows.cell_surface == "dry")
              & (rows.cell_speed_mps == 3.5) & (rows.cell_seed == 1)].iloc[0]
    from dcee_abs import make_controller, simulate
    again = simulate(make_controller("none"), "dry", 3.5, seed=1).metrics
    assert r["stop_distance_m"] == again.stop_distance_m


def test_sweep_report(local, capsys):
    assert main(["sweep-report", str(local)]) == 0
    assert (local / "summary.md").read_text().count("| oracle |") == 3
    assert (local / "ratio_distributions.png").stat().st_size > 0


def test_dask_local_cluster_gives_identical_rows(campaign, local, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        assert main(["sweep", str(campaign), "--out", str(out),
                     "--scheduler", cluster.scheduler_address]) == 0
    pd.testing.assert_frame_equal(_rows(out), _rows(local))


def test_resume_runs_only_what_is_missing(campaign, local, tmp_path, capsys):
    import shutil
    out = tmp_path / "resume"
    shutil.copytree(local, out)
    victims = sorted((out / "runs").glob("*.json"))[:3]
    for v in victims:
        v.unlink()
    (out / "runs.parquet").unlink()
    assert main(["sweep", str(campaign), "--out", str(out), "--workers", "1"]) == 0
    assert "21 already done, 3 to run" in capsys.readouterr().err
    pd.testing.assert_frame_equal(_rows(out), _rows(local))


# Long enough (60 stops, about 15 s on one worker) that the interrupt lands mid-campaign.
LONG_CAMPAIGN = """
controllers = ["oracle", "none"]
surfaces = ["dry", "wet", "snow"]
speeds = [20.0]
seeds = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
"""


def test_interrupted_sweep_loses_only_runs_in_flight(tmp_path):
    campaign = tmp_path / "long.toml"
    campaign.write_text(LONG_CAMPAIGN)
    out = tmp_path / "killed"
    # SIGINT back to its default in the child: a shell starts background jobs with it
    # ignored, and Python keeps an ignored SIGINT ignored.
    proc = subprocess.Popen([sys.executable, "-m", "dcee_abs.cli", "sweep", str(campaign),
                             "--out", str(out), "--workers", "1"],
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # (a first run on a fresh clone compiles the kernels first: wait long enough)
    deadline = time.time() + 300
    while (time.time() < deadline and proc.poll() is None
           and len(list((out / "runs").glob("*.json"))) < 3):
        time.sleep(0.05)
    assert proc.poll() is None, f"the sweep ended before it was interrupted: {proc.stderr.read()}"
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err and "run the same command" in err
    saved = list((out / "runs").glob("*.json"))
    assert 3 <= len(saved) < 60
    before = {p.name: json.loads(p.read_text()) for p in saved}   # every saved run is whole
    assert not list((out / "runs").glob(".*tmp"))
    assert main(["sweep", str(campaign), "--out", str(out), "--workers", "2"]) == 0
    assert len(_rows(out)) == 60 and len(list((out / "runs").glob("*.json"))) == 60
    for name, record in before.items():                            # kept, not re-run
        assert json.loads((out / "runs" / name).read_text()) == record


@pytest.mark.parametrize("text,needle", [
    (CAMPAIGN + "\nspeed = 3\n", "'speed'"),
    (CAMPAIGN.replace('"dry"', '"ice"'), "'ice'"),
    (CAMPAIGN.replace("2.5, 3.5", "-1.0"), "'speeds' = -1.0"),
    (CAMPAIGN.replace("0, 1", "0, 1.5"), "'seeds' = 1.5"),
    (CAMPAIGN.replace('"oracle", "none"', '"pid"'), "'pid'"),
    (CAMPAIGN.replace("wet->snow@0.2s", "wet->snow@-1s"), "-1"),
    (CAMPAIGN + "\n[settings.oracle]\nc = -5\n", "settings.oracle"),
    (CAMPAIGN + "\n[settings.csp]\namplitude = 0.01\n", "settings.csp"),
    ("controllers = [\"oracle\"]\n", "'surfaces' is missing"),
    (CAMPAIGN + "\nactuators = [\"drum\"]\n", "'drum'"),
    (CAMPAIGN + "\nwheel_sensors = [\"toothed:teeth=2\"]\n", "teeth 2"),
    (CAMPAIGN + "\nbody_speed = [\"no\"]\n", "'body_speed'"),
    (CAMPAIGN + "\nfaults = [\"bogus:U@0\"]\n", "'bogus'"),
    (CAMPAIGN + "\nbrakes = [\"rear\"]\n", "'brakes'"),
    (CAMPAIGN + "\nfaults = [[\"stuck:U@0\"]]\n", "'faults'"),
    ("controllers = [", "not valid TOML"),
])
def test_bad_campaign_file(tmp_path, capsys, text, needle):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


def test_campaign_draws_surfaces_from_a_named_distribution(tmp_path):
    from dcee_abs.experiments.sweep import load_campaign
    from dcee_abs.road import parse_road
    path = tmp_path / "w.toml"
    path.write_text('controllers = ["oracle"]\nspeeds = [5.0]\nseeds = [0]\n'
                    'surfaces = ["dry", { sample = 4, seed = 7, from = "world" }, '
                    '{ sample = 2, seed = 7, from = "ice" }]\n')
    camp = load_campaign(path)
    names = [c.surface for c in camp.cells]
    assert len(names) == 7 and names[0] == "dry"
    assert names == [c.surface for c in load_campaign(path).cells]     # the seed decides
    ice = [parse_road(n).surface for n in names[5:]]
    assert all(0.05 <= s.D <= 0.15 for s in ice)
    world = [parse_road(n).surface for n in names[1:5]]
    assert all(0.02 <= -s.optimal_slip <= 0.5 and 1.0 <= s.C <= 2.0 for s in world)


@pytest.mark.parametrize("spec,needle", [
    ('{ sample = 0, from = "world" }', "sample = 0"),
    ('{ sample = 2.5 }', "sample = 2.5"),
    ('{ sample = 3, from = "mars" }', "'mars' is not a distribution"),
    ('{ sample = 3, seed = -1 }', "seed = -1"),
    ('{ sample = 3, colour = "red" }', "unknown key 'colour'"),
    ('3', "must be a road string or a table"),
])
def test_bad_sample_tables_are_named(tmp_path, spec, needle):
    from dcee_abs.errors import InputError
    from dcee_abs.experiments.sweep import load_campaign
    path = tmp_path / "w.toml"
    path.write_text(f'controllers = ["oracle"]\nspeeds = [5.0]\nseeds = [0]\nsurfaces = [{spec}]\n')
    with pytest.raises(InputError) as err:
        load_campaign(path)
    assert needle in str(err.value)


SMALL = 'controllers = ["oracle", "none"]\nsurfaces = ["dry"]\nspeeds = [2.0]\nseeds = [0, 1]\n'


def _sweep(tmp_path, text, out="o", code=0):
    path = tmp_path / f"{out}.toml"
    path.write_text(text)
    assert main(["sweep", str(path), "--out", str(tmp_path / out), "--workers", "1"]) == code
    return tmp_path / out


def test_resume_verifies_every_record_and_reruns_what_fails(tmp_path, capsys):
    out = _sweep(tmp_path, SMALL)
    before = _rows(out)
    files = sorted((out / "runs").glob("*.json"))
    files[0].write_text(files[0].read_text()[:40])                       # truncated
    files[1].write_text(files[2].read_text())                            # another cell's row
    import re
    text = files[3].read_text()
    altered = re.sub(r'"stop_distance_m": [0-9.e+-]+', '"stop_distance_m": 1.0', text)
    assert altered != text
    files[3].write_text(altered)                                         # an altered number
    capsys.readouterr()
    assert main(["sweep", str(tmp_path / "o.toml"), "--out", str(out), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "3 to run" in err and err.count("not a whole record") == 3
    pd.testing.assert_frame_equal(_rows(out), before)


def test_a_directory_belongs_to_one_campaign(tmp_path, capsys):
    out = _sweep(tmp_path, SMALL)
    other = tmp_path / "other.toml"
    other.write_text(SMALL.replace("[2.0]", "[2.5]"))
    assert main(["sweep", str(other), "--out", str(out)]) == 2
    assert "another campaign" in capsys.readouterr().err


def test_duplicate_cells_run_once(tmp_path, capsys):
    out = _sweep(tmp_path, SMALL.replace('["dry"]', '["dry", "dry"]'))
    assert len(pd.read_parquet(out / "runs.parquet")) == 4
    assert "listed twice" in capsys.readouterr().err


def test_a_failing_cell_is_a_row_and_the_sweep_goes_on(tmp_path, capsys):
    text = ('controllers = ["oracle", "dcee"]\nsurfaces = ["dry"]\nspeeds = [2.0]\nseeds = [0]\n'
            '[settings.dcee]\nparticles = 50\ntrigger = "bogus"\n')
    out = _sweep(tmp_path, text, code=1)
    frame = pd.read_parquet(out / "runs.parquet")
    assert len(frame) == 2
    bad = frame[frame.cell_controller == "dcee"].iloc[0]
    assert "bogus" in bad["error"] and not bad["stopped"]
    assert main(["sweep-report", str(out)]) == 0
    report = (out / "summary.md").read_text()
    assert "1 failed" in report and "bogus" in report


def test_report_counts_a_run_that_did_not_stop_as_the_worst(tmp_path):
    text = ('controllers = ["none"]\nsurfaces = ["wet"]\nspeeds = [5.0]\nseeds = [0]\n'
            't_max = 0.2\n')
    out = _sweep(tmp_path, text)
    assert main(["sweep-report", str(out)]) == 0
    report = (out / "summary.md").read_text()
    assert "1 did not stop" in report and "inf (did not stop)" in report


def test_asking_for_time_series_later_writes_them(tmp_path):
    out = _sweep(tmp_path, SMALL)
    assert not (out / "timeseries").exists()
    _sweep(tmp_path, SMALL + "timeseries = true\n")
    assert len(list((out / "timeseries").glob("*.parquet"))) == 4


def test_report_on_an_empty_or_damaged_sweep_is_one_line(tmp_path, capsys):
    (tmp_path / "e" / "runs").mkdir(parents=True)
    assert main(["sweep-report", str(tmp_path / "e")]) == 2
    out = _sweep(tmp_path, SMALL)
    (out / "runs.parquet").write_bytes((out / "runs.parquet").read_bytes()[:100])
    capsys.readouterr()
    assert main(["sweep-report", str(out)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_ctrl_c_drops_the_run_in_flight_at_once(tmp_path):
    """The interrupt reaches only the command (not its workers): it must not wait for a
    long cell to finish."""
    campaign = tmp_path / "ice.toml"
    campaign.write_text('controllers = ["dcee"]\nsurfaces = ["12,1.5,0.1,0.5"]\n'
                        'speeds = [20.0]\nseeds = [0, 1]\n')
    proc = subprocess.Popen([sys.executable, "-m", "dcee_abs.cli", "sweep", str(campaign),
                             "--out", str(tmp_path / "o"), "--workers", "1"],
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(4.0)                           # the first cell (about 8 s of work) is running
    assert proc.poll() is None
    t0 = time.time()
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert time.time() - t0 < 3.0, "waited for the run in flight"
    assert proc.returncode == 130 and "Traceback" not in err


def test_campaign_brakes_sensors_and_faults_join_the_grid(tmp_path, capsys):
    """The command line's texts in a campaign; each row is what `run` gives for it."""
    path = tmp_path / "c.toml"
    path.write_text('controllers = ["bisection"]\nsurfaces = ["dry"]\nspeeds = [4.0]\n'
                    'seeds = [0]\nactuators = ["ideal", "hydraulic"]\n'
                    'faults = ["none", "stuck:omega_f@0.2 nan:U@0.1+0.05"]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    rows = pd.read_parquet(out / "runs.parquet")
    assert sorted(rows["cell_case"]) == sorted(
        ["", "hydraulic", "stuck:omega_f@0.2, nan:U@0.1+0.05",
         "hydraulic, stuck:omega_f@0.2, nan:U@0.1+0.05"])
    r = rows[rows["cell_case"] == "hydraulic, stuck:omega_f@0.2, nan:U@0.1+0.05"].iloc[0]
    assert r["actuator"].startswith("hydraulic") and r["faults"] == "stuck:omega_f@0.2 nan:U@0.1+0.05"
    from dcee_abs import make_controller, simulate
    from dcee_abs.faults import FaultySensors
    from dcee_abs.sensors import SpeedSensors
    again = simulate(make_controller("bisection"), "dry", 4.0, seed=0, actuator="hydraulic",
                     sensors=FaultySensors(SpeedSensors(), ["stuck:omega_f@0.2",
                                                           "nan:U@0.1+0.05"]))
    assert r["stop_distance_m"] == again.metrics.stop_distance_m
    assert r["fault_handling.status_omega_f"] == "stuck"
    assert main(["sweep-report", str(out)]) == 0
    report = (out / "summary.md").read_text()
    assert "brake, sensors, faults" in report and "| paper's car |" in report


def test_campaign_brakes_all_runs_the_four_wheel_car(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('controllers = ["oracle"]\nsurfaces = ["wet"]\nspeeds = [6.0]\n'
                    'seeds = [0]\nbrakes = ["front", "all"]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    rows = pd.read_parquet(out / "runs.parquet").set_index("cell_case")
    assert sorted(rows.index) == ["", "all brakes"]
    four, front = rows.loc["all brakes"], rows.loc[""]
    assert four["brakes"] == "all" and front["brakes"] == "front"
    assert four["stop_distance_m"] < 0.8 * front["stop_distance_m"]
    assert 0.99 < four["distance_ratio"] < 1.02            # to the four-wheel bound


def test_a_directory_belongs_to_one_version(tmp_path, capsys):
    import json
    out = _sweep(tmp_path, SMALL)
    manifest = out / "campaign.json"
    held = json.loads(manifest.read_text())
    manifest.write_text(json.dumps({**held, "version": "0.1.0"}))
    assert main(["sweep", str(tmp_path / "o.toml"), "--out", str(out)]) == 2
    assert "made by dcee-abs 0.1.0" in capsys.readouterr().err
