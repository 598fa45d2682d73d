"""Vehicle transfer functions from engine deflection, e.g. psi/xi (eqs 2, 129, 158)."""
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from dispersion.vehicle.assembly import plant_descriptor


@dataclass(frozen=True)
class TransferFunction:
    """``gain * prod(s - zeros) / prod(s - poles)`` for each sample of a batch.

    Attributes
    ----------
    poles, zeros : list of ndarray
        Per sample, complex [rad/s], sorted by frequency.
    gain : ndarray
        (N,) leading coefficient.
    """

    poles: list
    zeros: list
    gain: np.ndarray

    def __call__(self, s, i=0):
        s = np.asarray(s, complex)
        num = np.prod(s[..., None] - self.zeros[i], axis=-1)
        den = np.prod(s[..., None] - self.poles[i], axis=-1)
        return self.gain[i] * num / den


def vehicle_transfer(structure, p, output="psi"):
    """Transfer function from engine deflection xi to ``output``, no actuator.

    Parameters
    ----------
    structure : Structure
    p : dict of str to ndarray
        Batch of SI parameters, each (N,).
    output : str
        ``"psi"`` for psi/xi (eqs 2-4, 158, 163), ``"feedback"`` for the
        sensed signal over xi (psi_f/xi, eqs 129, 130, 145), or any other
        output of :func:`~dispersion.vehicle.assembly.plant_descriptor`.

    Returns
    -------
    TransferFunction

    Notes
    -----
    With engine inertia the transfer is proper but not strictly (the
    tail-wags-dog zeros, eq 131), and psi_f/xi is improper by one (rate
    gyro). The vehicle is driven by the engine acceleration u = xi'' through
    a double integrator; zeros are the finite generalized eigenvalues of the
    Rosenbrock pencil of (A, b, c, d) from u, and T(s) = s^2 T_u(s). This is
    a per-sample generalized eigenproblem: meant for nominal analysis and
    reports, not the Monte Carlo hot path.
    """
    desc = plant_descriptor(structure, p, actuator="input")
    A, b, bw = desc.standard()
    c, d, _ = desc.output(output, A, b, bw)
    chain = desc.layout.blocks[[lab for lab, _ in desc.layout.blocks].index("actuator")][1]
    keep = [i for i in range(A.shape[-1]) if i not in chain]
    n = A.shape[-1]
    poles, zeros, gains = [], [], []
    for k in range(A.shape[0]):
        pk = np.linalg.eigvals(A[k][np.ix_(keep, keep)])
        M = np.block([[A[k], b[k][:, None]], [c[k][None, :], np.array([[d[k]]])]])
        Nmat = np.zeros_like(M)
        Nmat[:n, :n] = np.eye(n)
        z = scipy.linalg.eigvals(M, Nmat)
        scale = 1.0 + np.max(np.abs(pk)) if pk.size else 1.0
        z = z[np.isfinite(z) & (np.abs(z) < 1e8 * scale)]
        s0 = 1j * 3.7 * scale
        t0 = s0**2 * (c[k] @ np.linalg.solve(s0 * np.eye(n) - A[k], b[k]) + d[k])
        g = t0 * np.prod(s0 - pk) / np.prod(s0 - z)
        order = lambda r: r[np.lexsort((r.imag, np.abs(r)))]
        poles.append(order(pk))
        zeros.append(order(z))
        gains.append(g.real if abs(g.imag) <= 1e-9 * abs(g) else g)
    return TransferFunction(poles, zeros, np.array(gains))
