"""dispersion: Monte Carlo dispersion and launch-availability analysis.

The data flow follows the package layout::

    scenario -> vehicle -> stability / loads -> sampling -> campaign
             -> aggregation -> report / cli

The method is that of NASA CR "Dynamic Stability of Space Vehicles, Vol. X:
Exit Stability" (Ringland, 1968), cited throughout as "the monograph".
"""
from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("dispersion")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+unknown"
