"""The dcee-abs command line: output, files, and one-line errors with exit 2."""

import json
import subprocess
import sys

import pytest

from dcee_abs.cli import RUN_JSON_KEYS, main


def test_run_json_is_one_object_with_the_keys(capsys):
    assert main(["run", "--controller", "oracle", "--surface", "wet", "--speed", "4",
                 "--seed", "3", "--json"]) == 0
    out = capsys.readouterr().out
    obj = json.loads(out)
    assert set(RUN_JSON_KEYS) <= set(obj)
    assert obj["controller"] == "oracle" and obj["surface"] == "wet" and obj["seed"] == 3
    assert obj["v0_mps"] == 4.0 and obj["v_stop_mps"] == 0.5
    assert obj["distance_ratio"] == pytest.approx(obj["stop_distance_m"] / obj["bound_distance_m"])


def test_run_table_and_out_files(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", "--controller", "none", "--surface", "5,1.4,0.9,-1", "--speed", "4",
                 "--switch-to", "snow", "--switch-at-distance", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "distance / bound" in text and "5,1.4,0.9,-1->snow@1m" in text
    for name in ("run.png", "timeseries.csv", "summary.json"):
        assert (out / name).stat().st_size > 0
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],x [m],U [m/s]")
    assert not list(out.glob(".*tmp"))            # no temporary files left behind


def test_parquet_time_series(tmp_path, capsys):
    pd = pytest.importorskip("pandas")
    assert main(["run", "--speed", "3", "--out", str(tmp_path), "--format", "parquet"]) == 0
    frame = pd.read_parquet(tmp_path / "timeseries.parquet")
    assert {"time", "U", "kappa_front"} <= set(frame.columns)


@pytest.mark.parametrize("argv,needle", [
    (["--controller", "pid"], "'pid'"),
    (["--surface", "ice"], "'ice'"),
    (["--surface", "1,2"], "'1,2'"),
    (["--surface", "5,1.4,0,-1"], "D=0"),
    (["--surface", "5,-1,1,-1"], "C=-1"),
    (["--surface", "nan,1.4,1,0"], "B=nan"),
    (["--speed", "0"], "speed '0'"),
    (["--speed", "-3"], "speed '-3'"),
    (["--speed", "fast"], "speed 'fast'"),
    (["--switch-to", "wet", "--switch-at", "-1"], "switch time '-1'"),
    (["--switch-to", "wet"], "--switch-at"),
    (["--switch-at", "0.5"], "--switch-to"),
    (["--switch-to", "mud", "--switch-at", "0.5"], "'mud'"),
    (["--switch-to", "wet", "--switch-at", "1", "--switch-at-distance", "2"], "not allowed"),
    # issue 16's list: each once went wrong (a traceback, 73 GB, a negative distance)
    (["--speed", "1e6"], "above 200 m/s"),
    (["--speed", "0.3"], "above the stop speed"),
    (["--seed=-1"], "seed -1"),
    (["--observer", "rpf", "--particles", "100000000"], "100000000"),
    (["--controller", "dcee", "--particles", "100000000"], "100000000"),
    (["--observer", "rpf", "--particles", "2.7"], "'2.7'"),
    (["--surface", "5,1e-9,1,-1"], "control periods"),
    (["--surface", "5,1.4,1e-300,-1"], "control periods"),
    (["--actuator", "hydraulic:tau=0"], "tau=0"),
    (["--actuator", "drum"], "'drum'"),
    (["--fault", "bogus:U@0"], "'bogus'"),
    (["--fault", "bias:U@0"], "needs a value"),
    (["--wheel-sensor", "magnetic"], "'magnetic'"),
    (["--wheel-sensor", "toothed:teeth=2"], "teeth 2"),
    (["--no-fault-handling"], "the oracle controller has no fault handling"),
    (["--prior", "mixed"], "--prior is a DCEE setting"),
    (["--controller", "csp", "--guard"], "--guard is a DCEE setting"),
    (["--controller", "csp", "--no-low-friction-prior"], "--low-friction-prior is a DCEE setting"),
    (["--surf", "wet"], "unrecognized arguments: --surf wet"),      # no abbreviations
    (["--road-m", "0.5"], "unrecognized arguments: --road-m"),
])
def test_bad_input_one_line_exit_2(argv, needle, capsys):
    assert main(["run", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dcee-abs: error:") and needle in err


def test_run_dcee_with_the_mixed_prior_and_the_guard(capsys):
    assert main(["run", "--speed", "5", "--controller", "dcee", "--particles", "300",
                 "--prior", "mixed", "--guard", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["stopped"] and obj["wheel_lock_longest_s"] <= 0.1


def test_run_dcee_without_the_low_friction_prior(capsys):
    assert main(["run", "--speed", "5", "--controller", "dcee", "--particles", "300",
                 "--surface", "snow", "--no-low-friction-prior", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["stopped"] and obj["wheel_lock_longest_s"] <= 0.1


def test_run_with_the_hydraulic_brake(capsys):
    assert main(["run", "--speed", "5", "--controller", "bisection", "--json",
                 "--actuator", "hydraulic:tau=0.03"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["actuator"] == "hydraulic:tau=0.03,dead=0.002,rate=30000" and obj["stopped"]


def test_run_with_sensor_faults(capsys):
    assert main(["run", "--speed", "5", "--controller", "bisection", "--json",
                 "--fault", "spike:omega_f:10sigma@0.1", "--fault", "dropout:U@0.2+0.05"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["faults"] == "spike:omega_f:10sigma@0.1 dropout:U@0.2+0.05"


def test_run_says_what_the_fault_handling_declared(capsys):
    assert main(["run", "--speed", "8", "--controller", "bisection", "--fault",
                 "stuck:omega_f@0.2"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("fault handling"))
    assert "declared at 0.2" in line and "omega_f stuck" in line
    assert "fallback braking" in out
    assert main(["run", "--speed", "8", "--controller", "bisection", "--json", "--fault",
                 "stuck:omega_f@0.2", "--no-fault-handling"]) == 0
    assert "fault_handling" not in json.loads(capsys.readouterr().out)


def test_run_with_toothed_rings_and_no_body_speed(capsys):
    assert main(["run", "--speed", "5", "--controller", "bisection", "--json",
                 "--wheel-sensor", "toothed:teeth=44", "--no-body-speed"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["sensors"] == "toothed:teeth=44 + no body speed" and obj["stopped"]


def test_unwritable_out_dir(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", "--speed", "2", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(blocker / "sub") in err


def test_installed_command_gives_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "dcee_abs.cli", "run", "--surface", "0,1,1,1"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


def test_run_with_observer(tmp_path, capsys):
    assert main(["run", "--speed", "3", "--observer", "rpf", "--particles", "200", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    est = obj["estimator"]
    for key in ("state_rel_error_step13", "D_rel_error_final", "theta_final", "resets"):
        assert key in est
    assert len(est["theta_final"]) == 4 and obj["particles"] == 200
    assert main(["run", "--speed", "3", "--observer", "rpf", "--particles", "200",
                 "--switch-to", "wet", "--switch-at", "0.05", "--no-retrogressive",
                 "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "D re-converged" in text
    assert (tmp_path / "estimates.png").stat().st_size > 0


@pytest.mark.parametrize("argv,needle", [
    (["--particles", "100"], "--observer"),
    (["--observer", "rpf", "--particles", "1"], "'1'"),
    (["--observer", "rpf", "--particles", "many"], "'many'"),
    (["--observer", "kalman"], "'kalman'"),
    (["--observer", "rpf", "--no-retrogressive", "--trigger", "innovation"], "contradict"),
])
def test_bad_observer_options(argv, needle, capsys):
    assert main(["run", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err


@pytest.mark.parametrize("road,flags", [
    ("dry->wet@0.5s", ["--surface", "dry", "--switch-to", "wet", "--switch-at", "0.5"]),
    ("dry->wet@9m", ["--surface", "dry", "--switch-to", "wet", "--switch-at-distance", "9"]),
])
def test_surface_grammar_equals_the_old_flags(road, flags, capsys):
    common = ["run", "--controller", "csp", "--speed", "6", "--seed", "2", "--json"]
    assert main([*common, "--surface", road]) == 0
    grammar = json.loads(capsys.readouterr().out)
    assert main([*common, *flags]) == 0
    old = json.loads(capsys.readouterr().out)
    for timing in ("controller_step_us_median", "controller_step_us_p99"):
        grammar.pop(timing), old.pop(timing)
    assert grammar == old and grammar["surface"] == road


def test_road_is_another_name_for_surface(capsys):
    # (argparse's abbreviations read ``--road wet`` as ``--road-mu wet`` before 0.9.24)
    common = ["run", "--controller", "csp", "--speed", "6", "--json"]
    assert main([*common, "--road", "wet"]) == 0
    road = json.loads(capsys.readouterr().out)
    assert main([*common, "--surface", "wet"]) == 0
    surface = json.loads(capsys.readouterr().out)
    for timing in ("controller_step_us_median", "controller_step_us_p99"):
        road.pop(timing), surface.pop(timing)
    assert road == surface and road["surface"] == "wet"


def test_surface_takes_a_chain(capsys):
    assert main(["run", "--surface", "dry->wet@0.3s->snow@0.6s", "--speed", "8", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["surface"] == "dry->wet@0.3s->snow@0.6s" and obj["stopped"]


BAD_ROADS = ["ice", "dry->wet", "dry->wet@1s->snow@20m", "dry->wet@2s->snow@1s", "dry->wet@-1s",
             "5,1.4,0,-1", "dry->wet@xm"]


@pytest.mark.parametrize("road", BAD_ROADS)
def test_command_line_and_campaign_reject_a_road_alike(road, tmp_path, capsys):
    from dcee_abs.errors import InputError
    from dcee_abs.experiments.sweep import load_campaign
    from dcee_abs.road import parse_road
    with pytest.raises(InputError) as err:
        parse_road(road)
    message = str(err.value)
    assert main(["run", "--surface", road]) == 2
    assert message in capsys.readouterr().err
    path = tmp_path / "c.toml"
    path.write_text(f'controllers = ["oracle"]\nsurfaces = [{json.dumps(road)}]\n'
                    'speeds = [5.0]\nseeds = [0]\n')
    with pytest.raises(InputError) as camp:
        load_campaign(path)
    assert message in str(camp.value)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err


TIR = str(__import__("pathlib").Path(__file__).parent / "fixtures" / "tir" / "Sedan_Pac02Tire.tir")


def test_tyre_command_table_json_and_plot(tmp_path, capsys):
    assert main(["tyre", TIR, "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["format"] == "MF 5.2" and len(obj["loads"]) == 10
    peaks = [r["peak_friction"] for r in obj["loads"]]
    assert all(a > b for a, b in zip(peaks, peaks[1:]))          # grip falls with load
    assert main(["tyre", TIR, "--road-mu", "0.6", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "peak friction" in text and (tmp_path / "tyre.png").stat().st_size > 0


def test_run_with_a_tyre_file_equals_the_grammar(capsys):
    common = ["run", "--controller", "csp", "--speed", "6", "--seed", "1", "--json"]
    assert main([*common, "--tyre", TIR, "--road-mu", "0.6"]) == 0
    flags = json.loads(capsys.readouterr().out)
    assert main([*common, "--surface", f"tir:{TIR}*0.6"]) == 0
    grammar = json.loads(capsys.readouterr().out)
    for timing in ("controller_step_us_median", "controller_step_us_p99"):
        flags.pop(timing), grammar.pop(timing)
    flags.pop("surface"), grammar.pop("surface")
    assert flags == grammar and flags["stopped"]


@pytest.mark.parametrize("argv,needle", [
    (["run", "--tyre", "missing.tir"], "cannot be read"),
    (["run", "--road-mu", "0.5"], "--road-mu goes with --tyre"),
    (["run", "--tyre", TIR, "--road-mu", "-1"], "road friction scale '-1'"),
    (["run", "--tyre", TIR, "--surface", "wet"], "--tyre sets the whole road"),
    (["tyre", str(__import__("pathlib").Path(__file__).parents[1] / "README.md")],
     "not a tyre property file"),
])
def test_tyre_mistakes_one_line_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err


def test_a_used_out_directory_keeps_only_this_run(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", "--speed", "3", "--observer", "rpf", "--particles", "100",
                 "--out", str(out)]) == 0
    assert (out / "estimates.png").exists()
    assert main(["run", "--speed", "3", "--out", str(out), "--format", "parquet"]) == 0
    assert not (out / "estimates.png").exists() and not (out / "timeseries.csv").exists()
    assert (out / "timeseries.parquet").exists()


@pytest.mark.parametrize("make,needle", [
    (lambda p: p.mkdir(), "is a directory"),
    (lambda p: p.write_bytes(b"\xff\xfe\x00binary"), "not a text file"),
    (lambda p: p.write_text('controllers = [["oracle"]]\nsurfaces = ["dry"]\nspeeds = [1.0]\n'
                            'seeds = [0]\n'), "unknown controller"),
    (lambda p: p.write_text('controllers = ["oracle"]\nsurfaces = ["dry"]\nspeeds = [1.0]\n'
                            'seeds = [0]\nt_max = inf\n'), "finite"),
])
def test_campaign_file_mistakes_one_line(tmp_path, capsys, make, needle):
    path = tmp_path / "c.toml"
    make(path)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err


def test_a_first_run_says_it_compiles(tmp_path):
    import os
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "empty-cache"))
    proc = subprocess.run([sys.executable, "-m", "dcee_abs.cli", "run", "--surface", "ice"],
                          capture_output=True, text=True, env=env)
    assert proc.returncode == 2 and "compiling the numerical kernels" in proc.stderr
    from dcee_abs.numerics import kernels_cached
    assert kernels_cached()                  # this checkout has run kernels before


def test_a_road_that_returns_something_else_is_named():
    from dcee_abs import InputError, make_controller, simulate

    class Odd:
        name = "odd"

        def surfaces_at(self, t, x_front, x_rear):
            return "dry"

    with pytest.raises(InputError, match="surfaces_at returned 'dry'"):
        simulate(make_controller("oracle"), Odd(), 5.0)


def test_run_brakes_all_four_wheels(capsys):
    assert main(["run", "--speed", "10", "--controller", "oracle", "--json",
                 "--brakes", "all"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["brakes"] == "all" and obj["stopped"]
    assert 0.99 < obj["distance_ratio"] < 1.02        # the four-wheel bound
    assert main(["run", "--speed", "10", "--controller", "oracle", "--brakes", "rear"]) == 2
    assert "brakes" in capsys.readouterr().err


def test_bench_names_a_bad_brake_in_one_line():
    proc = subprocess.run([sys.executable, "-m", "dcee_abs.cli", "bench", "--actuator", "nope"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "unknown actuator 'nope'" in proc.stderr and "Traceback" not in proc.stderr
