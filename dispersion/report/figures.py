"""Shared plumbing of the report figures: a headless pyplot and atomic PNG writes."""
import os
import tempfile
from pathlib import Path

from dispersion.errors import DispersionError


def pyplot():
    """matplotlib.pyplot on the Agg backend, or a clear error when the plot extra is missing."""
    try:
        import matplotlib
    except ImportError:
        raise DispersionError("plots need matplotlib: pip install 'dispersion[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path, dpi=110):
    """Write ``fig`` to ``path`` as PNG through a temporary file and a rename, then close it."""
    plt = pyplot()
    path = Path(path)
    if not path.parent.is_dir():
        plt.close(fig)
        raise DispersionError(f"cannot write {path}: no directory {path.parent}")
    try:
        fd, tmp = tempfile.mkstemp(suffix=".png", dir=path.parent)
    except OSError as e:
        plt.close(fig)
        raise DispersionError(f"cannot write {path}: {e.strerror}") from e
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError as e:
        raise DispersionError(f"cannot write {path}: {e.strerror}") from e
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
