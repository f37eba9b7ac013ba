"""`dcee-abs reproduce --quick` writes every expected file."""

from dcee_abs.cli import main

FIGURES = ("fig01_slip_friction", "fig04_D_without_retrogressive", "fig05_speed_sweep",
           "fig06_estimated_curves", "fig07_parameters_dry_to_wet", "fig08_forces_dry_to_wet",
           "fig09_uncertainty", "fig10_11_comparison")


def test_reproduce_quick_writes_every_file(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    expected = [f"{f}.{ext}" for f in FIGURES for ext in ("png", "svg")]
    expected += ["table.md", "report.md", "report.html", "results.json"]
    for name in expected:
        assert (out / name).stat().st_size > 0, name
    assert not list(out.glob(".*tmp"))
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(FIGURES)
    md = (out / "report.md").read_text()
    assert all(f"{f}.png" in md for f in FIGURES)
    table = (out / "table.md").read_text()
    for needle in ("DCEE stop time", "csp slower", "bisection longer", "state error",
                   "re-convergence", "oracle"):
        assert needle in table
    assert "report.html" in capsys.readouterr().out
