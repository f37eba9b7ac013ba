"""The benchmark's parts run and report sane figures (no timing is asserted)."""

from dcee_abs.experiments import bench


def test_bench_parts_report_their_figures():
    c = bench.controller_step_times(250, v0=3.0)
    assert c["particles"] == 250 and c["steps"] > 100
    assert 0 < c["median_us"] <= c["p99_us"] <= c["max_us"]
    assert bench.plant_speed(0.05) > 0
    assert bench.reference_us(5) > 0
    m = bench.machine()
    assert m["cpus"] >= 1 and m["numpy"]
    text = bench.format_bench({"machine": m, "default_particles": 250, "controller": [c],
                               "plant_sim_s_per_wall_s": 1.0, "dcee_stop_new_process_s": 2.0,
                               "peak_rss_mb": 100.0})
    assert "250 (default)" in text and "simulated s per wall s" in text
    assert "machine speed check" in text


def test_the_bench_times_dcee_with_the_brake_it_is_given():
    c = bench.controller_step_times(250, v0=3.0, actuator="hydraulic")
    assert c["steps"] > 0 and c["median_us"] > 0
