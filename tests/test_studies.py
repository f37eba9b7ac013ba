"""The study scripts run end to end on a small case and write what they claim."""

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
