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
