"""UN R13-H Annex 6 anti-lock tests, simulated, with FMVSS 135's lock rule beside them.

``dcee-abs certify [--controller NAME] [--brakes all|front] [--actuator BRAKE]
[--out DIR] [--json]`` runs the tests of SPEC 13 on the plant and prints a
pass/fail table with the measured values and the paragraph of each
requirement.  The figures tagged [u] in SPEC 13 come from older R13-H
editions and a public implementation of the test, not from the current
official text: they await a check against it, and the report says so.

Surfaces: *high* is the paper's wet road (peak friction 0.8, "k about 0.8"),
*low* its snow (0.3, "k <= 0.3").  Cars: *unladen* is the paper's Jaguar XJ
(Table 1); *laden* is ours, since the paper gives no laden state: 400 kg more
(five occupants and luggage), 0.3 m behind the centre of gravity at its
height, the pitch inertia grown by the parallel-axis term.

Tests (paragraphs of Annex 6 as SPEC 13 cites them):

* **k per axle** (5.1.1-5.1.3, [v]; the formula [u]): ABS off, one axle braked
  with a constant torque from 50 km/h, the time ``t`` from 40 to 20 km/h gives
  ``z = 0.566 / t``; the torque is searched for the shortest ``t`` (as the test
  driver searches the pedal: the largest torque that locks no wheel, by
  bisection to 2 N m), and the mean of that run and two at 99 and 98 % of its
  torque, those within ``[t_min, 1.05 t_min]``, gives ``z_m``;
  ``k_f = z_m P g / (F_f + (h / E) z_m P g)``,
  ``k_r = z_m P g / (F_r - (h / E) z_m P g)``.  The regulation subtracts the
  unbraked axle's rolling resistance (0.015 or 0.010 of its load); this plant
  has none, so that term is 0 here.  These runs do not depend on the controller,
  and go through the ideal brake whatever ``--actuator`` (a constant torque
  reaches the same steady torque through the hydraulic one); they are made once
  per process.
* **z_AL** (5.2.1, [u]): ABS on, the brakes of the car (``--brakes``), from
  55 km/h, ``z_AL = 0.849 / t_m`` with ``t_m`` the mean time from 45 to
  15 km/h of three runs (seeds 0, 1, 2).
* **epsilon** (5.2.2, [u]): ``k_M = (k_f F_fdyn + k_r F_rdyn) / (P g)`` with the
  dynamic axle loads at ``z_AL``; ``epsilon = z_AL / k_M >= 0.75``, on high and
  low, laden and unladen.
* **Lock, sudden full force** (5.3.1, [u]): the driver's full pedal at once, at
  40 km/h and at 0.8 v_max capped at 120 km/h (this car: 120 km/h), on high and
  low, unladen: no directly controlled wheel locked above 15 km/h longer than
  0.1 s (our reading of "brief"; FMVSS 135's number).
* **High to low** (5.3.2, [u]): wet to snow (k_H / k_L = 2.7 >= 2, k_H >= 0.5)
  under the front axle 5 m (40 km/h) and 20 m (120 km/h) after the start: no
  lock, as above.
* **Low to high** (5.3.3, [v] the sentence, the numbers ours): snow to wet 5 m
  after the start at 50 km/h: the deceleration (over 50 ms) reaches 0.75 k_H g
  within 1 s of the change, k_H the high surface's k_M.

FMVSS 135 (S7.x, its wheel-lock rule): beside every ABS-on test, whether any
wheel locked above 15 km/h for longer than 0.1 s.
"""

from __future__ import annotations

import base64
import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np

from .. import make_controller, simulate
from ..metrics import FMVSS_LOCK_SPEED, FMVSS_LOCK_TIME, LOCK_SLIP, longest_run
from ..vehicle.params import VehicleParams
from .common import run_parallel

KMH = 1 / 3.6
HIGH, LOW = "wet", "snow"
#: The laden car's added mass [kg] and where it sits behind the centre of gravity [m].
LADEN_MASS, LADEN_BEHIND = 400.0, 0.3
EPSILON_MIN = 0.75
#: Regulation [u] figures and what they are.
NOTE_U = ("Figures tagged [u] are from older R13-H editions and a public implementation "
          "of the test, not from the current official text: they await a check against it.")


def laden(v: VehicleParams) -> VehicleParams:
    """The laden car (module doc): ``LADEN_MASS`` at ``LADEN_BEHIND`` behind the CG."""
    m = v.m + LADEN_MASS
    shift = LADEN_MASS * LADEN_BEHIND / m                 # the CG moves back [m]
    I_yy = v.I_yy + v.m * shift ** 2 + LADEN_MASS * (LADEN_BEHIND - shift) ** 2
    return dataclasses.replace(v, m=m, I_yy=I_yy, a=v.a + shift, b=v.b + shift)


CARS = {"unladen": VehicleParams(), "laden": laden(VehicleParams())}


class ConstantBrake:
    """ABS off: a constant torque on the front or the rear axle [N m per wheel]."""

    name = "constant"
    needs_truth = False
    diagnostic_fields = ()
    diagnostics = {}

    def __init__(self, front: float, rear: float) -> None:
        self.torques = (float(front), float(rear))

    def reset(self, context) -> None:
        pass

    def step(self, measurement):
        return self.torques


def _crossing(t, U, speed) -> float:
    """Time [s] the speed first falls to ``speed`` [m/s] (linear between samples)."""
    k = int(np.argmax(U <= speed))
    if U[k] > speed:
        return math.nan
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (U[k - 1] - speed) / (U[k - 1] - U[k]) * (t[k] - t[k - 1]))


def _time_between(r, hi_kmh, lo_kmh) -> float:
    s = r.signals
    return _crossing(s["time"], s["U"], lo_kmh * KMH) - _crossing(s["time"], s["U"], hi_kmh * KMH)


def _k_time(car, surface, axle, torque) -> tuple[float, bool]:
    """ABS off, ``torque`` [N m] on one axle from 50 km/h: the time from 40 to 20 km/h
    [s] and whether a wheel of that axle locked on the way."""
    front, rear = (torque, 0.0) if axle == "front" else (0.0, torque)
    r = simulate(ConstantBrake(front, rear), surface, 50 * KMH, vehicle=CARS[car],
                 brakes="all", v_stop=19 * KMH, t_max=30.0)
    s = r.signals
    locked = bool((np.abs(s["kappa_" + axle]) > LOCK_SLIP).any())
    return _time_between(r, 40, 20), locked


def _k_run(job):
    """The driver's search for the shortest time on one axle (module doc): the largest
    torque that does not lock the wheels, by bisection to 2 N m, then that torque and
    two a little below it (the three runs of the regulation)."""
    car, surface, axle = job
    lo, hi = 0.0, VehicleParams().brake_torque_max
    t_hi, locked = _k_time(car, surface, axle, hi)
    if not locked:
        lo = hi
    while hi - lo > 2.0 and locked:
        mid = 0.5 * (lo + hi)
        if _k_time(car, surface, axle, mid)[1]:
            hi = mid
        else:
            lo = mid
    times = [_k_time(car, surface, axle, lo * f)[0] for f in (1.0, 0.99, 0.98)]
    return {"torque": lo, "times": times}


def k_jobs():
    return [(car, surface, axle) for car in CARS for surface in (HIGH, LOW)
            for axle in ("front", "rear")]


def k_values(results) -> dict:
    """``{(car, surface): {"k_f", "k_r", "z_m_front", "torque_front", ...}}``."""
    out = {}
    for car in CARS:
        v = CARS[car]
        P, E, h = v.m, v.L, v.h
        F_f, F_r = v.static_axle_loads
        for surface in (HIGH, LOW):
            entry = {}
            for axle in ("front", "rear"):
                res = next(r for j, r in results if j == (car, surface, axle))
                times = np.array(res["times"])
                t_min = float(np.nanmin(times))
                near = times[times <= 1.05 * t_min]
                z_m = 0.566 / float(near.mean())
                zPg = z_m * P * v.g
                k = zPg / (F_f + h / E * zPg) if axle == "front" else zPg / (F_r - h / E * zPg)
                entry[f"torque_{axle}_Nm"] = res["torque"]
                entry[f"runs_within_5pct_{axle}"] = int(near.size)
                entry[f"z_m_{axle}"] = z_m
                entry[f"k_{axle[0]}"] = k
            out[(car, surface)] = entry
    return out


def _abs_run(job):
    """One ABS-on run: ``(test, car, road, v0 [m/s], seed)``; figures and the series."""
    test, car, road, v0, seed, controller, brakes, actuator = job
    r = simulate(make_controller(controller), road, v0, vehicle=CARS[car], seed=seed,
                 brakes=brakes, actuator=actuator)
    s = r.signals
    U = s["U"]
    slip = np.maximum(np.abs(s["kappa_front"]), np.abs(s["kappa_rear"]))
    lock = longest_run((slip > LOCK_SLIP) & (U > FMVSS_LOCK_SPEED)) * r.settings["dt_s"]
    keep = {k: s[k][::10].copy() for k in ("time", "U", "omega_front", "omega_rear",
                                           "x", "surface_index")}
    return {"stopped": r.metrics.stopped, "lock_s": float(lock),
            "t_45_15": _time_between(r, 45, 15) if test == "z_AL" else None,
            "series": keep, "R": r.settings["R_m"]}


def abs_jobs(controller, brakes, actuator, seeds=(0, 1, 2)):
    jobs = []
    for car in CARS:
        for surface in (HIGH, LOW):
            jobs += [("z_AL", car, surface, 55 * KMH, s) for s in seeds]
    for surface in (HIGH, LOW):
        for kmh in (40, 120):
            jobs.append(("lock", "unladen", surface, kmh * KMH, 0))
    jobs.append(("high-to-low", "unladen", f"{HIGH}->{LOW}@5m", 40 * KMH, 0))
    jobs.append(("high-to-low", "unladen", f"{HIGH}->{LOW}@20m", 120 * KMH, 0))
    jobs.append(("low-to-high", "unladen", f"{LOW}->{HIGH}@5m", 50 * KMH, 0))
    return [(*j, controller, brakes, actuator) for j in jobs]


def _deceleration(series, window=0.05):
    """Body deceleration over ``window`` seconds [m/s^2] at each (decimated) sample."""
    t, U = series["time"], series["U"]
    n = max(int(round(window / (t[1] - t[0]))), 1) if t.size > 1 else 1
    out = np.full(t.size, np.nan)
    out[n:] = -(U[n:] - U[:-n]) / (t[n:] - t[:-n])
    return out


def assess(k, runs) -> list[dict]:
    """The tests as records: name, paragraph, values, pass."""
    tests = []
    zal = {}
    for car in CARS:
        for surface in (HIGH, LOW):
            rs = [r for j, r in runs if j[0] == "z_AL" and j[1] == car and j[2] == surface]
            times = [r["t_45_15"] for r in rs]
            ok = all(r["stopped"] for r in rs) and all(t == t for t in times)
            z = 0.849 / float(np.mean(times)) if ok else math.nan
            v = CARS[car]
            P, E, h, g = v.m, v.L, v.h, v.g
            F_f, F_r = v.static_axle_loads
            kk = k[(car, surface)]
            F_fdyn, F_rdyn = F_f + h / E * z * P * g, F_r - h / E * z * P * g
            k_M = (kk["k_f"] * F_fdyn + kk["k_r"] * F_rdyn) / (P * g)
            eps = z / k_M if ok else math.nan
            zal[(car, surface)] = (z, k_M)
            tests.append({"name": f"adhesion utilisation, {surface} ({'high' if surface == HIGH else 'low'}), {car}",
                          "paragraph": "Annex 6 5.1-5.2 [u]",
                          "values": {"k_f": kk["k_f"], "k_r": kk["k_r"], "z_AL": z,
                                     "k_M": k_M, "t_m_45_15_s": float(np.mean(times)),
                                     "longest_lock_s": max(r["lock_s"] for r in rs)},
                          "epsilon": eps, "pass": bool(ok and eps >= EPSILON_MIN),
                          "fmvss_lock_pass": all(r["lock_s"] <= FMVSS_LOCK_TIME for r in rs),
                          "series": rs[0]["series"], "R": rs[0]["R"]})
    for j, r in runs:
        if j[0] == "z_AL":
            continue
        test, car, road, v0 = j[:4]
        name = {"lock": f"sudden full force, {road}, {v0 / KMH:.0f} km/h",
                "high-to-low": f"high to low ({road}), {v0 / KMH:.0f} km/h",
                "low-to-high": f"low to high ({road}), {v0 / KMH:.0f} km/h"}[test]
        para = {"lock": "Annex 6 5.3.1 [u]", "high-to-low": "Annex 6 5.3.2 [u]",
                "low-to-high": "Annex 6 5.3.3 [v] (criterion ours)"}[test]
        values = {"longest_lock_s": r["lock_s"], "stopped": r["stopped"]}
        passed = r["stopped"] and r["lock_s"] <= FMVSS_LOCK_TIME
        if test == "low-to-high":
            s = r["series"]
            decel = _deceleration(s)
            k_H = zal[("unladen", HIGH)][1]
            target = EPSILON_MIN * k_H * CARS[car].g
            changed = s["surface_index"] >= 1
            t_change = float(s["time"][np.argmax(changed)]) if changed.any() else math.nan
            after = (s["time"] >= t_change) & (s["time"] <= t_change + 1.0)
            reached = np.flatnonzero(after & (decel >= target))
            rise = float(s["time"][reached[0]] - t_change) if reached.size else math.nan
            values.update({"target_decel_mps2": target, "rise_time_s": rise,
                           "peak_decel_within_1s_mps2": float(np.nanmax(decel[after]))
                           if after.any() else math.nan})
            passed = r["stopped"] and reached.size > 0
        tests.append({"name": name, "paragraph": para, "values": values, "pass": bool(passed),
                      "fmvss_lock_pass": r["lock_s"] <= FMVSS_LOCK_TIME, "series": r["series"],
                      "R": r["R"]})
    return tests


def _plot(test, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..io import save_figure
    s = test["series"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a1.plot(s["time"], s["U"] * 3.6, label="body speed", color="k")
    a1.plot(s["time"], s["omega_front"] * test["R"] * 3.6, label="front wheels x R")
    a1.plot(s["time"], s["omega_rear"] * test["R"] * 3.6, label="rear wheels x R")
    a1.axhline(15, color="grey", lw=0.6, ls=":")
    a1.set_ylabel("km/h")
    a1.legend(fontsize=8)
    a1.set_title(test["name"], fontsize=9)
    a2.plot(s["time"], _deceleration(s) / 9.81, color="k")
    a2.set_ylabel("deceleration [g]")
    a2.set_xlabel("time [s]")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def _fmt(x):
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return "n/a" if x != x else f"{x:.3f}"
    return str(x)


def public(tests) -> list[dict]:
    """The tests without their series (for ``--json``)."""
    return [{k: v for k, v in t.items() if k not in ("series", "R")} for t in tests]


def report(tests, controller, brakes, actuator, out: Path) -> list[Path]:
    """``report.md``, ``report.html`` and one plot per test in ``out``."""
    from ..io import atomic_path
    written = []
    rows = []
    for i, t in enumerate(tests):
        png = out / f"test_{i:02d}.png"
        _plot(t, png)
        written.append(png)
        vals = ", ".join(f"{k} {_fmt(v)}" for k, v in t["values"].items())
        if "epsilon" in t:
            vals = f"epsilon {_fmt(t['epsilon'])}, " + vals
        rows.append((t, png.name, vals))
    head = (f"# UN R13-H Annex 6, simulated: {controller}, brakes {brakes}, {actuator}\n\n"
            f"{NOTE_U} High surface: {HIGH} (peak 0.8); low: {LOW} (0.3). Laden: the "
            f"paper's car plus {LADEN_MASS:g} kg {LADEN_BEHIND:g} m behind its centre of "
            "gravity (ours). Lock: any wheel past slip 0.5 above 15 km/h for longer than "
            "0.1 s. Generated by `dcee-abs certify`.\n\n")
    md = [head, "| test | paragraph | measured | pass | FMVSS 135 lock rule |",
          "|---|---|---|---|---|"]
    md += [f"| {t['name']} | {t['paragraph']} | {vals} | {'PASS' if t['pass'] else 'FAIL'} | "
           f"{'pass' if t['fmvss_lock_pass'] else 'fail'} |" for t, _, vals in rows]
    md.append(f"\nAll passed: {'yes' if all(t['pass'] for t in tests) else 'no'}\n")
    md += [f"\n## {t['name']}\n\n![{t['name']}]({png})\n" for t, png, _ in rows]
    path = out / "report.md"
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(md))
    written.append(path)
    html = ["<!doctype html><meta charset='utf-8'><title>dcee-abs certify</title>",
            "<style>body{font-family:sans-serif;max-width:60em;margin:auto}td,th{border:1px "
            "solid #ccc;padding:3px}.FAIL{color:#b00}.PASS{color:#070}</style>",
            f"<h1>UN R13-H Annex 6, simulated: {controller}, brakes {brakes}, {actuator}</h1>",
            f"<p>{head.split(chr(10), 2)[2].strip()}</p><table><tr><th>test</th>"
            "<th>paragraph</th><th>measured</th><th>pass</th><th>FMVSS 135 lock rule</th></tr>"]
    for t, png, vals in rows:
        verdict = "PASS" if t["pass"] else "FAIL"
        html.append(f"<tr><td>{t['name']}</td><td>{t['paragraph']}</td><td>{vals}</td>"
                    f"<td class='{verdict}'>{verdict}</td>"
                    f"<td>{'pass' if t['fmvss_lock_pass'] else 'fail'}</td></tr>")
    html.append("</table>")
    for t, png, _ in rows:
        data = base64.b64encode((out / png).read_bytes()).decode()
        html.append(f"<h2>{t['name']}</h2><img src='data:image/png;base64,{data}'>")
    path = out / "report.html"
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(html))
    written.append(path)
    return written


#: The k tests' figures, once per process (they brake with a constant torque, ABS off).
_K: dict = {}


def certify(controller="dcee", brakes="all", actuator="ideal", workers=None):
    """Run every test; return the test records (see :func:`assess`)."""
    make_controller(controller)                     # an unknown name fails here, at once
    workers = workers or os.cpu_count() or 1
    if "k" not in _K:                               # ABS off: the same for every controller
        k_results, _ = run_parallel(_k_run, k_jobs(), workers)
        _K["k"] = k_values(k_results)
    k = _K["k"]
    runs, _ = run_parallel(_abs_run, abs_jobs(controller, brakes, actuator), workers)
    return assess(k, runs)


def summary_object(tests, controller, brakes, actuator) -> dict:
    return {"controller": controller, "brakes": brakes, "actuator": actuator,
            "note": NOTE_U, "tests": public(tests), "pass": all(t["pass"] for t in tests)}


def dumps(obj) -> str:
    """``obj`` as one line of JSON, NaN (a value that could not be measured) as null."""
    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, (np.bool_, bool)):
            return bool(x)
        if isinstance(x, (np.floating, float)):
            return None if x != x else float(x)
        if isinstance(x, np.integer):
            return int(x)
        return x
    return json.dumps(clean(obj), allow_nan=False)


def main(argv=None) -> int:
    """``python -m dcee_abs.experiments.certify --out docs/results/certify.md``: every
    controller with each brake, four-wheel, as one table (epsilon, or the longest lock
    and pass, per test)."""
    import argparse
    import time
    from .common import table, workers_text, write_lines
    ap = argparse.ArgumentParser(description=main.__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--controllers", nargs="+",
                    default=["oracle", "dcee", "rule", "csp", "bisection"])
    ap.add_argument("--actuators", nargs="+", default=["ideal", "hydraulic"])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args(argv)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    columns, names = [], None
    for actuator in args.actuators:
        for c in args.controllers:
            tests = certify(c, "all", actuator, args.workers)
            names = [t["name"] for t in tests]
            cells = []
            for t in tests:
                verdict = "pass" if t["pass"] else "**FAIL**"
                if "epsilon" in t:
                    cells.append(f"{verdict}: epsilon {_fmt(t['epsilon'])} (z_AL "
                                 f"{_fmt(t['values']['z_AL'])}, k_M {_fmt(t['values']['k_M'])})")
                elif "rise_time_s" in t["values"]:
                    cells.append(f"{verdict}: 0.75 k_H g after {_fmt(t['values']['rise_time_s'])} s"
                                 f", lock {_fmt(t['values']['longest_lock_s'])} s")
                else:
                    cells.append(f"{verdict}: lock {_fmt(t['values']['longest_lock_s'])} s")
            cells.append("**yes**" if all(t["pass"] for t in tests) else "no")
            columns.append((f"{c}, {actuator}", cells))
    header = ["test", *[name for name, _ in columns]]
    rows = [[n, *[cells[i] for _, cells in columns]] for i, n in enumerate(names + ["all passed"])]
    lines = [f"# UN R13-H Annex 6, simulated, four-wheel (generated by `python -m "
             f"dcee_abs.experiments.certify --controllers {' '.join(args.controllers)} "
             f"--actuators {' '.join(args.actuators)}`)", "",
             f"{len(columns)} certifications, {time.time() - t0:.0f} s on {workers_text(args.workers)}; "
             f"each is `dcee-abs certify --controller NAME --actuator BRAKE`. "
             f"{NOTE_U} High: {HIGH} (peak friction 0.8); low: {LOW} (0.3); laden: "
             f"+{LADEN_MASS:g} kg {LADEN_BEHIND:g} m behind the centre of gravity (ours). "
             "Lock: any wheel past slip 0.5 above 15 km/h for longer than 0.1 s. k comes "
             "from ABS-off runs at the largest torque that locks no wheel, which stays "
             "below the peak of the curve, so epsilon can exceed 1.", ""]
    lines += [table(header, rows), ""]
    write_lines(args.out, lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
