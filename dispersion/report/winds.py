"""Plots of wind profiles."""
import os
import tempfile
from pathlib import Path

import numpy as np

from dispersion.errors import DispersionError
from dispersion.winds.profile import speed_direction


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise DispersionError("plots need matplotlib: pip install 'dispersion[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_profile(altitude_m, u_ms, v_ms, title, path):
    """PNG of u, v and speed, direction against altitude, written atomically to ``path``."""
    plt = _pyplot()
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
    path = Path(path)
    if not path.parent.is_dir():
        plt.close(fig)
        raise DispersionError(f"cannot write {path}: no directory {path.parent}")
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
