"""The closed loop a fly-through integrates, with the inputs its nonlinearities need.

The vehicle (:func:`~dispersion.vehicle.assembly.plant_descriptor`) and the
autopilot (:func:`~dispersion.vehicle.assembly.autopilot_controller`) are
closed through the error ``e = -feedback`` (psi_c = 0: the nominal attitude
program is the reference). Two inputs drive it: the wind angle of attack
alpha_w (eq 1) and the command excess ``d = xi_c - sat(xi_c)`` that the
engine deflection limit removes (section 3.2.1), so the plant sees
``xi_c - d``. With the drift terms of eq 1 a lateral displacement state
``y`` (y' = v) is appended.

An ideal actuator (xi = xi_c, eq 17) gives the plant no deflection state, but the
fly-through reads the deflection as a state. It gets one, ``xi``, without dynamics
(a zero row and column of A: nothing depends on it): the step matrices set it to the
command at each step's end (:attr:`FlySystem.ideal_actuator`), and the kernel stops it
at the engine limit, so that it is the deflection ``sat(xi_c)``.
"""
from dataclasses import dataclass

import numba
import numpy as np

from dispersion.vehicle.assembly import plant_and_autopilot


@dataclass
class FlySystem:
    """``x' = A x + B_w alpha_w + B_d d`` for a batch, with named outputs.

    Attributes
    ----------
    A : ndarray, (N, n, n)
    B_w, B_d : ndarray, (N, n)
    outputs : dict of str to (C (N, n), D_w (N,))
        Those asked of :func:`flythrough_system`, of ``alpha``, ``command``
        (xi_c before the limit), ``error`` (e, the input of the autopilot and
        its integrator), ``lateral_acceleration`` (y_b) and
        ``angular_acceleration`` (psi''), each ``C x + D_w alpha_w`` with d = 0.
    index : dict of str to int
        States read directly: ``psi``, ``xi``, ``xi_dot`` (servo), ``v``,
        ``y``, ``integrator`` (when K_I != 0); ``filter`` is the (start, stop)
        range of the filter's states.
    ideal_actuator : bool
        The deflection is the command (xi = xi_c): state ``xi`` has no
        dynamics in ``A``; the step matrices make it the command at the
        step's end (module notes).
    """

    A: np.ndarray
    B_w: np.ndarray
    B_d: np.ndarray
    outputs: dict
    index: dict
    names: tuple
    command_d: np.ndarray = None         # (N,) feedthrough of d into the command
    ideal_actuator: bool = False

    def take(self, idx):
        """The loop of samples ``idx`` only."""
        return FlySystem(self.A[idx], self.B_w[idx], self.B_d[idx],
                         {k: (C[idx], D[idx]) for k, (C, D) in self.outputs.items()}, self.index, self.names,
                         None if self.command_d is None else self.command_d[idx], self.ideal_actuator)

    def limited(self, engine, integrator):
        """The loop with the engine held at its limit and/or the integrator held still.

        Returns ``(A, B_w, b)`` of ``x' = A x + B_w aw + b sigma L``. With the engine input fixed at
        ``sigma L`` (sigma = +-1) the excess is ``d = (C_u x + D_u aw - sigma L)/(1 - D_ud)``,
        substituted into the loop; a held integrator has a zero row.
        """
        A, B_w, b = self.A.copy(), self.B_w.copy(), np.zeros_like(self.B_w)
        if engine:
            Cu, Cu_w = self.outputs["command"]
            Bd = self.B_d / (1.0 - self.command_d)[:, None]
            A += Bd[:, :, None] * Cu[:, None, :]
            B_w += Bd * Cu_w[:, None]
            b = -Bd
        if integrator:
            iz = self.index["integrator"]
            A[:, iz], B_w[:, iz], b[:, iz] = 0.0, 0.0, 0.0
        return A, B_w, b


#: the outputs :func:`flythrough_system` can form (:class:`FlySystem`)
OUTPUTS = ("alpha", "command", "error", "lateral_acceleration", "angular_acceleration")


def flythrough_system(structure, p, outputs=OUTPUTS):
    """Assemble the closed loop of a batch of parameter sets.

    Parameters
    ----------
    structure : Structure
        With ``infinite_velocity`` (eq 4) there is no drift and no ``y``.
    p : dict of str to ndarray
        SI parameters, each (N,).
    outputs : sequence of str
        The outputs to form, of :data:`OUTPUTS` (``command`` always).

    Returns
    -------
    FlySystem
    """
    desc, (Ap, Bp, Bwp), (cp, dp, dwp), k = plant_and_autopilot(structure, p)
    N, n_p = Ap.shape[:2]
    m = k.A.shape[-1]
    drift = "v" in desc.layout.names
    ideal = "xi" not in desc.layout.names          # the ideal actuator: the deflection is the command
    n = n_p + m + ideal + drift                    # + the ideal actuator's xi (module notes), + drift y
    # e = -(cp xp + dp u + dwp aw), u = Ck xk + Dk e - d  =>  e = g (-(cp xp + dp Ck xk + dwp aw) + dp d)
    g = 1.0 / (1.0 + dp * k.D)
    Ce = np.zeros((N, n))
    Ce[:, :n_p] = -g[:, None] * cp
    Ce[:, n_p:n_p + m] = -(g * dp)[:, None] * k.C
    Ce_w, Ce_d = -g * dwp, g * dp
    Cu = k.D[:, None] * Ce
    Cu[:, n_p:n_p + m] += k.C
    Cu_w, Cu_d = k.D * Ce_w, k.D * Ce_d

    Bp_full = np.zeros((N, n))
    Bp_full[:, :n_p] = Bp
    Bk_full = np.zeros((N, n))
    Bk_full[:, n_p:n_p + m] = k.B
    A = np.empty((N, n, n))
    drive = np.flatnonzero(np.any(Bp != 0, axis=0))              # the engine command drives the actuator's rows
    _closed_loop_matrix(Ap, k.A, Bp, k.B, Cu, Ce, drive, desc.layout.index("v") if drift else -1, A)
    names = desc.layout.names + tuple(f"{lab}_{i}" for i, lab in enumerate(k.labels)) + ("xi",) * ideal + ("y",) * drift
    B_w = np.zeros((N, n))
    B_w[:, :n_p] = Bwp
    B_w += Bp_full * Cu_w[:, None] + Bk_full * Ce_w[:, None]
    B_d = Bp_full * (Cu_d - 1.0)[:, None] + Bk_full * Ce_d[:, None]

    def closed(c, du, dw):
        """Closed-loop row of a plant output ``c xp + du u + dw aw`` (with d = 0)."""
        row = du[:, None] * Cu
        row[:, :n_p] += c
        return row, dw + du * Cu_w

    alpha_c, _, alpha_w = desc.outputs["alpha"]
    psi_d = desc.layout.index("psi_dot")
    form = {                              # formed only when asked for
        "alpha": lambda: closed(alpha_c, np.zeros(N), alpha_w),
        "command": lambda: (Cu, Cu_w),
        "error": lambda: (Ce, Ce_w),
        "lateral_acceleration": lambda: closed(*desc.output("lateral_acceleration", Ap, Bp, Bwp)),
        "angular_acceleration": lambda: closed(Ap[:, psi_d], Bp[:, psi_d], Bwp[:, psi_d]),
    }
    outputs = {name: form[name]() for name in dict.fromkeys(("command", *outputs))}
    index = {"psi": desc.layout.index("psi"), "xi": n_p + m if ideal else desc.layout.index("xi")}
    if drift:
        index.update(v=desc.layout.index("v"), y=n - 1)
    if "xi_dot" in desc.layout.names:
        index["xi_dot"] = desc.layout.index("xi_dot")
    if structure.integrator:
        index["integrator"] = n_p + k.labels.index("integrator")
    if "filter" in k.labels:
        index["filter"] = (n_p + k.labels.index("filter"), n_p + len(k.labels))
    return FlySystem(A, B_w, B_d, outputs, index, names, Cu_d, ideal)


@numba.njit(cache=True)
def _closed_loop_matrix(Ap, Ak, Bp, Bk, Cu, Ce, drive, v, A):
    """``A = diag(Ap, Ak, 0) + [Bp; 0; 0] Cu + [0; Bk; 0] Ce`` per sample, and ``y' = v`` (``v >= 0``).

    The plant (N, n_p, n_p) driven by the command ``u = Cu x`` on its rows ``drive`` (the
    actuator's), the controller (N, m, m) by the error ``e = Ce x``; compiled, one sample at a time,
    where numpy made a pass over the whole (N, n, n) stack for each term.
    """
    N, n_p, m, n = Ap.shape[0], Ap.shape[1], Ak.shape[1], A.shape[1]
    for s in range(N):
        for i in range(n):
            for j in range(n):
                A[s, i, j] = 0.0
        for i in range(n_p):
            for j in range(n_p):
                A[s, i, j] = Ap[s, i, j]
        for i in range(m):
            for j in range(m):
                A[s, n_p + i, n_p + j] = Ak[s, i, j]
        for r in drive:
            for j in range(n):
                A[s, r, j] += Bp[s, r] * Cu[s, j]
        for i in range(m):
            for j in range(n):
                A[s, n_p + i, j] += Bk[s, i] * Ce[s, j]
        if v >= 0:
            A[s, n - 1, v] = 1.0
