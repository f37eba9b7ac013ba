"""The paper's figures, redrawn from our runs (SPEC 9).

Each function takes finished :class:`~dcee_abs.SimulationResult` objects (or
nothing, for Fig. 1) and returns a matplotlib Figure.  Axes carry units, the
truth is drawn beside every estimate, and every figure says what it shows.
"""

from __future__ import annotations

import numpy as np

from ..road import PRESETS, magic_formula

TRUTH = dict(color="k", ls="--", lw=1.0)


def _fig(rows, cols=1, size=(8, 6), **kw):
    import matplotlib.pyplot as plt
    return plt.subplots(rows, cols, figsize=size, constrained_layout=True, squeeze=False, **kw)


def fig1_slip_curves():
    """Fig. 1: friction against braking slip, and the normalised wheel acceleration.

    The wheel acceleration is the one that holds the slip constant on a quarter car,
    ``omega_dot R / g = -(1 - lam) mu(lam)``: a wheel-deceleration threshold picks a
    different slip on every surface.
    """
    fig, ax = _fig(2, 1, (7, 7), sharex=True)
    lam = np.linspace(0, 1, 1001)
    for name, s in PRESETS.items():
        mu = -s.mu(-lam)
        line, = ax[0, 0].plot(lam, mu, label=f"{name} (peak {s.peak_friction:.2f} at "
                                             f"{-s.optimal_slip:.3f})")
        ax[0, 0].plot(-s.optimal_slip, s.peak_friction, "o", color=line.get_color())
        ax[1, 0].plot(lam, -(1 - lam) * mu, color=line.get_color(), label=name)
    ax[0, 0].set_ylabel(r"friction coefficient $\mu$ [-]")
    ax[0, 0].set_title("Magic Formula, Table 2 surfaces")
    ax[0, 0].legend()
    ax[1, 0].set_ylabel(r"$\dot\omega R / g$ at constant slip [-]")
    ax[1, 0].set_xlabel(r"braking slip $\lambda = -\kappa$ [-]")
    for a in ax[:, 0]:
        a.grid(True, alpha=0.3)
    return fig


def fig5_speed_sweep(results, inset=None):
    """Fig. 5: DCEE stops from 10 to 100 mph on dry; the 30 mph estimates beside."""
    fig, ax = _fig(1, 2, (13, 5), gridspec_kw={"width_ratios": [2, 1]})
    for r in results:
        line, = ax[0, 0].plot(r.time, r["U"], lw=1)
        ax[0, 0].plot(r.time, r["omega_front"] * r.settings["R_m"], lw=0.6, alpha=0.7,
                      color=line.get_color())
    mph = [r.settings["v0_mps"] / 0.44704 for r in results]
    ax[0, 0].set_title(f"DCEE, dry, {min(mph):.0f}-{max(mph):.0f} mph: body speed (thick) "
                       "and front wheel speed x R (thin)")
    ax[0, 0].set_xlabel("time [s]")
    ax[0, 0].set_ylabel("speed [m/s]")
    if inset is not None:
        r = inset
        R = r.settings["R_m"]
        ax[0, 1].plot(r.time, r["U"], **TRUTH, label="U true")
        ax[0, 1].plot(r.time, r["est_U"], lw=1, label="U estimated")
        ax[0, 1].plot(r.time, r["omega_front"] * R, color="0.4", ls=":", label=r"$\omega_f R$ true")
        ax[0, 1].plot(r.time, r["est_omega_f"] * R, lw=1, label=r"$\omega_f R$ estimated")
        ax[0, 1].set_title(f"estimation at {r.settings['v0_mps'] / 0.44704:.0f} mph")
        ax[0, 1].set_xlabel("time [s]")
        ax[0, 1].legend(fontsize="small")
    for a in ax[0]:
        a.grid(True, alpha=0.3)
    return fig


def fig6_estimated_curves(results):
    """Fig. 6: estimated against true slip-friction curves at the end of the stop."""
    fig, ax = _fig(1, len(results), (5 * len(results), 4.5))
    lam = np.linspace(0, 0.6, 601)
    for a, r in zip(ax[0], results):
        s = r.signals
        true = [s[f"surface_{c}"][-1] for c in "BCDE"]
        est = [s[f"est_{c}"][-1] for c in "BCDE"]
        a.plot(lam, -magic_formula(-lam, *true), **TRUTH, label="true")
        a.plot(lam, -magic_formula(-lam, *est), label="estimated (end of stop)")
        used = -s["kappa_front"][(s["U"] > 2.0) & (r.time > 0.05)]
        a.axvspan(np.percentile(used, 5), np.percentile(used, 95), color="C2", alpha=0.15,
                  label="slips visited (5-95 %)")
        a.set_title(r.settings["surface"])
        a.set_xlabel(r"braking slip $\lambda$ [-]")
        a.grid(True, alpha=0.3)
    ax[0, 0].set_ylabel(r"$\mu$ [-]")
    ax[0, 0].legend(fontsize="small")
    return fig


def fig7_parameters(r):
    """Fig. 7: B, C, D, E and the slope angle of the curve at zero slip, dry to wet.

    The paper's arcsin(BCD) is undefined for BCD > 1 (dry: 9.5); the angle of the
    slope BCD is arctan(BCD), drawn here.
    """
    fig, ax = _fig(5, 1, (8, 11), sharex=True)
    s = r.signals
    for a, c in zip(ax[:4, 0], "BCDE"):
        a.fill_between(r.time, s[f"est_{c}"] - s[f"est_std_{c}"], s[f"est_{c}"] + s[f"est_std_{c}"],
                       alpha=0.3, lw=0, label=r"mean $\pm$ std")
        a.plot(r.time, s[f"est_{c}"], lw=1, label="estimate")
        a.plot(r.time, s[f"surface_{c}"], **TRUTH, label="truth")
        a.set_ylabel(f"{c} [-]")
    # The paper plots arcsin(BCD), "the angle of the slope"; BCD is 9.5 on dry, where
    # arcsin is undefined.  The angle of a slope BCD is arctan(BCD): that is drawn.
    bcd = np.degrees(np.arctan(s["est_B"] * s["est_C"] * s["est_D"]))
    bcd_true = np.degrees(np.arctan(s["surface_B"] * s["surface_C"] * s["surface_D"]))
    ax[4, 0].plot(r.time, bcd, lw=1, label="estimate")
    ax[4, 0].plot(r.time, bcd_true, **TRUTH, label="truth")
    ax[4, 0].set_ylabel("arctan(BCD) [deg]")
    ax[4, 0].set_xlabel("time [s]")
    ax[0, 0].set_title(f"DCEE tyre estimates, {r.settings['surface']}")
    ax[0, 0].legend(fontsize="small")
    for a in ax[:, 0]:
        a.grid(True, alpha=0.3)
    return fig


def fig4_D_without_retrogressive(r):
    """Fig. 4: D estimate and its particle min/max without retrogressive resampling."""
    fig, ax = _fig(1, 1, (8, 4))
    s = r.signals
    a = ax[0, 0]
    a.fill_between(r.time, s["est_min_D"], s["est_max_D"], alpha=0.25, lw=0,
                   label="particles min-max")
    a.plot(r.time, s["est_D"], lw=1, label="mean")
    a.plot(r.time, s["surface_D"], **TRUTH, label="truth")
    a.set_title(f"D without retrogressive resampling, {r.settings['surface']}")
    a.set_xlabel("time [s]")
    a.set_ylabel("D [-]")
    a.legend()
    a.grid(True, alpha=0.3)
    return fig


def fig8_forces(r):
    """Fig. 8: front tyre force, estimated and true, against the peak available."""
    fig, ax = _fig(1, 1, (8, 4.5))
    s = r.signals
    a = ax[0, 0]
    a.plot(r.time, -s["Fx_front"] / 2e3, label="true force, one front tyre")
    a.plot(r.time, s["peak_front"] / 2e3, **TRUTH, label="true peak available")
    a.plot(r.time, s["ctrl_F_bar"] / 1e3, lw=0.8, label=r"DCEE predicted $\bar F$")
    a.plot(r.time, s["ctrl_F_star_bar"] / 1e3, lw=0.8, label=r"DCEE predicted peak $\bar F^*$")
    a.set_title(f"Tyre forces, {r.settings['surface']}")
    a.set_xlabel("time [s]")
    a.set_ylabel("force [kN]")
    a.legend(fontsize="small")
    a.grid(True, alpha=0.3)
    return fig


def fig9_uncertainty(with_retro, without_retro):
    """Fig. 9: the predicted tracking-error uncertainty P with and without retrogressive."""
    fig, ax = _fig(1, 1, (8, 4))
    a = ax[0, 0]
    for r, label in ((with_retro, "with retrogressive"), (without_retro, "without")):
        a.semilogy(r.time, np.maximum(r["ctrl_P"], 1e-3), lw=0.8, label=label)
    a.set_title(f"Uncertainty of the force tracking error, {with_retro.settings['surface']}")
    a.set_xlabel("time [s]")
    a.set_ylabel(r"$P_{k+1|k}$ [N$^2$]")
    a.legend()
    a.grid(True, alpha=0.3)
    return fig


def fig10_11_comparison(results):
    """Figs. 10-11: DCEE, CSP, Bisection from 20 m/s: speeds and total tyre force."""
    fig, ax = _fig(2, 1, (8, 8), sharex=True)
    for r in results:
        line, = ax[0, 0].plot(r.time, r["U"], lw=1.2, label=f"{r.settings['controller']} U")
        ax[0, 0].plot(r.time, r["omega_front"] * r.settings["R_m"], lw=0.6, alpha=0.8,
                      color=line.get_color())
        ax[1, 0].plot(r.time, -(r["Fx_front"] + r["Fx_rear"]) / 1e3, lw=0.8,
                      color=line.get_color(), label=r.settings["controller"])
    ax[0, 0].set_ylabel("speed [m/s] (thin: wheel x R)")
    ax[0, 0].set_title(f"Comparison from {results[0].settings['v0_mps']:g} m/s, "
                       f"{results[0].settings['surface']}")
    ax[0, 0].legend(fontsize="small")
    ax[1, 0].set_ylabel("total tyre braking force [kN]")
    ax[1, 0].set_xlabel("time [s]")
    ax[1, 0].legend(fontsize="small")
    for a in ax[:, 0]:
        a.grid(True, alpha=0.3)
    return fig
