"""Plots of a braking run; each function takes optional axes and returns them."""

from __future__ import annotations

import numpy as np


def plot_run(result, axes=None):
    """Four stacked panels: speeds, slip, front forces, brake torque.

    Parameters
    ----------
    result : SimulationResult
    axes : sequence of 4 matplotlib Axes, optional
        Drawn into if given; otherwise a new figure is made.

    Returns
    -------
    ndarray of Axes
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 10), constrained_layout=True)
    s = result.signals
    t = result.time
    R = result.settings["R_m"]
    title = f"{result.settings.get('controller')} on {result.settings.get('surface')}, " \
            f"v0 = {result.settings.get('v0_mps'):g} m/s"
    ax = axes[0]
    ax.plot(t, s["y_U"], color="0.8", lw=0.5, label="U measured")
    ax.plot(t, s["U"], label="U body")
    ax.plot(t, s["omega_front"] * R, label=r"$\omega_f R$")
    ax.plot(t, s["omega_rear"] * R, "--", label=r"$\omega_r R$")
    ax.set_ylabel("speed [m/s]")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize="small")

    ax = axes[1]
    ax.plot(t, s["kappa_front"], label=r"$\kappa_f$")
    ax.plot(t, s["kappa_rear"], label=r"$\kappa_r$")
    if "ctrl_kappa_ref" in s:
        ax.plot(t, s["ctrl_kappa_ref"], "k:", label=r"$\kappa_{ref}$")
    ax.set_ylim(max(-1.05, float(np.min(s["kappa_front"], initial=0)) - 0.05), 0.05)
    ax.set_ylabel("slip ratio [-]")
    ax.legend(loc="lower right", fontsize="small")

    ax = axes[2]
    ax.plot(t, -s["Fx_front"] / 1e3, label=r"$-F_{x,f}$ (front axle)")
    ax.plot(t, s["peak_front"] / 1e3, "k--", label="peak available, front")
    if "ctrl_F_bar" in s:      # DCEE's predicted force and peak, per tyre: x2 for the axle
        ax.plot(t, 2 * s["ctrl_F_bar"] / 1e3, color="C3", lw=0.8, alpha=0.8,
                label=r"estimated $\bar F$ (DCEE)")
        ax.plot(t, 2 * s["ctrl_F_star_bar"] / 1e3, color="C4", lw=0.8, alpha=0.8,
                label=r"estimated peak $\bar F^*$ (DCEE)")
    ax.plot(t, s["Fz_front"] / 1e3, label=r"$F_{z,f}$")
    ax.plot(t, s["Fz_rear"] / 1e3, label=r"$F_{z,r}$")
    ax.set_ylabel("force [kN]")
    ax.legend(loc="lower right", fontsize="small")

    ax = axes[3]
    ax.plot(t, s["torque"], label="u per front wheel")
    ax.set_ylabel("brake torque [N m]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="lower right", fontsize="small")
    for a in axes:
        a.grid(True, alpha=0.3)
    return np.asarray(axes)


def plot_estimates(result, axes=None):
    """Estimates against the truth: states and the four tyre coefficients.

    Each panel shows the posterior mean, the particles' min-max range (light)
    and the truth (black, dashed).  Needs a run with an observer.

    Parameters
    ----------
    result : SimulationResult
    axes : sequence of 7 matplotlib Axes, optional

    Returns
    -------
    ndarray of Axes
    """
    import matplotlib.pyplot as plt

    s = result.signals
    if "est_U" not in s:
        raise ValueError("this run had no observer: nothing to plot")
    if axes is None:
        fig, axes = plt.subplots(7, 1, sharex=True, figsize=(8, 14), constrained_layout=True)
        fig.suptitle(f"{result.settings.get('observer')} with {result.settings.get('particles')} "
                     f"particles beside {result.settings.get('controller')}, "
                     f"{result.settings.get('surface')}")
    t = result.time
    truth = {"U": s["U"], "omega_f": s["omega_front"], "omega_r": s["omega_rear"],
             "B": s["surface_B"], "C": s["surface_C"], "D": s["surface_D"], "E": s["surface_E"]}
    units = {"U": "U [m/s]", "omega_f": r"$\omega_f$ [rad/s]", "omega_r": r"$\omega_r$ [rad/s]",
             "B": "B [-]", "C": "C [-]", "D": "D [-]", "E": "E [-]"}
    for ax, name in zip(axes, truth):
        ax.fill_between(t, s[f"est_min_{name}"], s[f"est_max_{name}"], color="C0", alpha=0.15,
                        lw=0, label="particles min-max")
        ax.fill_between(t, s[f"est_{name}"] - s[f"est_std_{name}"],
                        s[f"est_{name}"] + s[f"est_std_{name}"], color="C0", alpha=0.3, lw=0,
                        label=r"mean $\pm$ std")
        ax.plot(t, s[f"est_{name}"], color="C0", lw=1, label="estimate")
        ax.plot(t, truth[name], "k--", lw=1, label="truth")
        lo = min(float(np.min(truth[name])), float(np.percentile(s[f"est_{name}"], 2)))
        hi = max(float(np.max(truth[name])), float(np.percentile(s[f"est_{name}"], 98)))
        pad = 0.15 * (hi - lo) + 1e-3 * max(abs(hi), 1.0)
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(units[name])
        ax.grid(True, alpha=0.3)
    if "est_diag_reset" in s:
        for tr in t[s["est_diag_reset"] > 0]:
            for ax in axes[3:]:
                ax.axvline(tr, color="C3", lw=0.6, alpha=0.6)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time [s]  (red lines: retrogressive resets)")
    return np.asarray(axes)


def plot_tyre(surface, rows, axes=None):
    """A ``.tir`` tyre as engineers look at it: ``Fx0 / Fz`` against braking slip at
    several loads, and ``B, C, D, E``, peak slip and peak friction against load.

    Parameters
    ----------
    surface : TirSurface
    rows : list of dict
        :func:`~dcee_abs.road.tir.tyre_table` of the surface.
    axes : sequence of 3 matplotlib Axes, optional

    Returns
    -------
    matplotlib Figure
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), constrained_layout=True)
    else:
        fig = axes[0].figure
    lam = np.linspace(0.0, 1.0, 401)
    loads = [r["Fz_N"] for r in rows]
    for Fz in loads[::3]:
        axes[0].plot(lam, -surface.fx0(-lam, Fz) / Fz, label=f"{Fz:.0f} N")
    axes[0].set_xlabel("braking slip [-]")
    axes[0].set_ylabel(r"$-F_{x0} / F_z$ [-]")
    axes[0].legend(title="load")
    for key, style in (("D", "-"), ("C", "--"), ("E", ":")):
        axes[1].plot(loads, [r[key] for r in rows], style, label=key)
    ax_b = axes[1].twinx()
    ax_b.plot(loads, [r["B"] for r in rows], "k-.", label="B (right)")
    axes[1].set_xlabel("tyre load [N]")
    axes[1].set_ylabel("C, D, E [-]")
    ax_b.set_ylabel("B [-]")
    axes[1].legend(loc="upper left")
    ax_b.legend(loc="upper right")
    axes[2].plot(loads, [-r["peak_slip"] for r in rows], label="peak slip")
    axes[2].plot(loads, [r["peak_friction"] for r in rows], label="peak friction")
    axes[2].set_xlabel("tyre load [N]")
    axes[2].legend()
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{surface.name} ({surface.tyre.format})")
    return fig
