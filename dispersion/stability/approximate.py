"""Approximate root of a lightly damped mode by expansion about its natural frequency.

Section 4.2.5.3 (eqs 137-144, 154): with the rest of the loop closed, the
k-th bending mode obeys ``m (s^2 + 2 zeta omega s + omega^2) q = G(s) q``,
where G(s) gathers everything the mode feels back through the vehicle and
the autopilot. Expanding about ``s_1 = -zeta omega + j omega`` gives

    Delta s = -j [G(j w) - zeta w G'(j w)] / (2 m w [1 + j G'(j w)/(2 m w)])   (eq 143)

and, neglecting G', ``Delta s = -j G(j w) / (2 m w)`` (eq 154).
"""
from dataclasses import dataclass

import numpy as np

from dispersion.vehicle.assembly import open_loop, plant_descriptor


@dataclass(frozen=True)
class ExpandedRoot:
    """Result of the expansion for one mode [rad/s]."""

    mode: str
    G: complex                 # G(j omega) / m, eq 153 [1/s^2]
    root_eq154: complex        # neglecting G'
    root_eq143: complex        # with the G' correction (eq 144 derivative)


def bending_root_expansion(condition, p, mode, delta=1e-4):
    """Eqs 143 and 154 for bending mode ``mode`` of the first sample of ``p``.

    Parameters
    ----------
    condition : Condition
    p : dict of str to ndarray
        Parameters (only sample 0 is used).
    mode : str
        Bending mode name (``bending.<mode>.*``).
    delta : float
        Frequency step of the derivative G' (eq 144) [rad/s].

    Returns
    -------
    ExpandedRoot

    Notes
    -----
    G(s) is obtained from the closed-loop response of the mode coordinate to
    a generalized force F on the mode: ``q/F = 1 / (m (s^2 + 2 zeta w s +
    w^2) - G(s))``.
    """
    p1 = {k: v[:1] for k, v in p.items()}
    loop = open_loop(condition.structure, p1)
    A = loop.closed_loop()[0]
    desc = plant_descriptor(condition.structure, p1)
    qd = desc.layout.index(f"q_dot_{mode}")
    q = desc.layout.index(f"q_{mode}")
    m, w, z = (p1[f"bending.{mode}.{k}"][0] for k in ("m", "omega", "zeta"))
    force = np.zeros(desc.A.shape[-1])
    force[qd] = 1.0 / m
    b = np.zeros(A.shape[0])
    b[:len(force)] = np.linalg.solve(desc.E[0], force)
    eye = np.eye(A.shape[0])

    def G(s):
        return m * (s * s + 2 * z * w * s + w * w) - 1.0 / np.linalg.solve(s * eye - A, b)[q]

    s1 = 1j * w
    g = G(s1)
    gp = (G(s1 + 1j * delta) - g) / (1j * delta)
    s0 = -z * w + 1j * w
    eq154 = s0 - 1j * g / (2 * m * w)
    eq143 = s0 - 1j * (g - z * w * gp) / (2 * m * w * (1 + 1j * gp / (2 * m * w)))
    return ExpandedRoot(mode, complex(g / m), complex(eq154), complex(eq143))
