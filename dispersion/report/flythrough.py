"""Plot of one fly-through: q-alpha, engine deflection and wind against altitude."""
import numpy as np

from dispersion.report.figures import pyplot, save_figure
from dispersion.units import display_unit

DEG = np.pi / 180


def plot_flythrough(result, winds, system, title, path, sample=0):
    """PNG of a kept time history (``fly_through(..., histories=[sample])``), written atomically.

    Parameters
    ----------
    result : FlyResult
    winds : Winds
        The in-plane winds that were flown.
    system : {"SI", "US"}
        Display units (:func:`dispersion.units.display_unit`): altitude in km or kft, q-alpha
        in kPa*deg or psf*deg, wind in m/s or ft/s; angles in degrees.
    """
    plt = pyplot()
    h = result.histories
    j = list(h["samples"]).index(sample)
    length, f_length = display_unit("m", system)
    qa_unit, f_qa = display_unit("Pa*rad", system)
    speed, f_speed = display_unit("m/s", system)
    alt = h["altitude"] * f_length / 1000.0
    alt_label = f"altitude [k{length}]"
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(11, 5.5), sharey=True)
    qa_plane = h["dynamic_pressure"][:, None] * np.abs(h["alpha"][:, j]) * f_qa
    a.plot(h["q_alpha"][:, j] * f_qa, alt, color="k", label="combined")
    a.plot(qa_plane[:, 0], alt, lw=0.9, label="pitch")
    a.plot(qa_plane[:, 1], alt, lw=0.9, label="yaw")
    if result.q_alpha_limit is not None:
        a.axvline(result.q_alpha_limit * f_qa, color="C3", ls="--", lw=1, label="limit")
    a.set_xlabel(f"q alpha [{qa_unit}]")
    a.set_ylabel(alt_label)
    xi = h["engine_deflection"][:, j] / DEG
    b.plot(xi[:, 0], alt, label="pitch")
    b.plot(xi[:, 1], alt, label="yaw")
    for s in (-1, 1):
        b.axvline(s * result.engine_limit / DEG, color="C3", ls="--", lw=1)
    b.set_xlabel("engine deflection [deg]")
    z = winds.altitude_m * f_length / 1000.0
    shown = z <= alt.max() * 1.05
    c.plot(winds.along[sample, shown] * f_speed, z[shown], label="along track (tail +)")
    c.plot(winds.cross[sample, shown] * f_speed, z[shown], label="cross track (right +)")
    c.axvline(0, color="0.7", lw=0.8)
    c.set_xlabel(f"wind [{speed}]")
    for ax in (a, b, c):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a.set_ylim(alt.min(), alt.max())
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
