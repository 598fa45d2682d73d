"""Loads: fly dispersed vehicles up through their winds and record q-alpha, engine deflection and
bending moments (monograph sections 3.3.3, 4.3.2.2).

Data flow: :mod:`~dispersion.loads.atmosphere` (dynamic pressure) and
:mod:`~dispersion.loads.trajectory` (the ``[ascent]`` schedule and its dispersion) feed
:mod:`~dispersion.loads.system` (the closed loop with its wind and limit inputs), discretised by
:mod:`~dispersion.loads.discretize` and stepped by :mod:`~dispersion.loads.flythrough` (its compiled
step loop is :mod:`~dispersion.loads.kernel`).
"""
from dispersion.loads.flythrough import FlyResult, Gusts, Winds, add_gusts, fly_through, in_plane_winds, step_wind
from dispersion.loads.trajectory import condition_reference, dispersion_factors, relative_paths

__all__ = ["FlyResult", "Gusts", "Winds", "add_gusts", "condition_reference", "dispersion_factors", "fly_through",
           "in_plane_winds", "relative_paths", "step_wind"]
