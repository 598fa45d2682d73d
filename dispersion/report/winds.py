"""Plots of wind profiles."""
import numpy as np

from dispersion.report.figures import pyplot, save_figure
from dispersion.winds.profile import speed_direction


def plot_profile(altitude_m, u_ms, v_ms, title, path):
    """PNG of u, v and speed, direction against altitude, written atomically to ``path``."""
    plt = pyplot()
    z = np.asarray(altitude_m) / 1000.0
    speed, direction = speed_direction(u_ms, v_ms)
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(10, 5), sharey=True)
    a.plot(u_ms, z, label="u (toward east)")
    a.plot(v_ms, z, label="v (toward north)")
    a.axvline(0, color="0.7", lw=0.8)
    a.set_xlabel("wind component [m/s]")
    a.set_ylabel("geometric altitude [km]")
    a.legend(fontsize=8)
    b.plot(speed, z, color="k")
    b.set_xlabel("speed [m/s]")
    c.plot(direction, z, ".", ms=3, color="C3")
    c.set_xlim(0, 360)
    c.set_xticks([0, 90, 180, 270, 360])
    c.set_xlabel("direction from [deg]")
    for ax in (a, b, c):
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
