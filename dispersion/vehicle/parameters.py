"""Resolve a batch of parameter sets into the coefficients the equations use.

All functions are complex-safe (no ``abs``, no comparisons on values) so the
assembly can be differentiated by complex step (zones of exclusion, RSS).
"""
from types import SimpleNamespace

import numpy as np


def batch_parameters(condition, n=1, overrides=None):
    """Broadcast a condition's nominal parameters to a batch.

    Parameters
    ----------
    condition : Condition
    n : int
        Batch size N.
    overrides : dict of str to array_like, optional
        Parameter paths to arrays of shape (N,) (or scalars) replacing the
        nominal values.

    Returns
    -------
    dict of str to ndarray, each of shape (N,)
    """
    out = {k: np.full(n, v) for k, v in condition.params.items()}
    for key, value in (overrides or {}).items():
        if key not in out:
            raise KeyError(key)
        out[key] = np.broadcast_to(np.asarray(value), (n,)).copy()
    return out


def rigid_body_coefficients(p):
    """Moment and force coefficients of the rigid body, eq 1.

    Returns mu_alpha, mu_c [1/s^2]; F_alpha/M, T_c/M [m/s^2 per rad]; and I, M
    where known. Explicit values win over derived ones: mu_alpha is
    F_alpha l_alpha / I only when mu_alpha is not given.
    """
    g = p.get
    mu_alpha = g("rigid_body.mu_alpha")
    if mu_alpha is None:
        mu_alpha = g("rigid_body.F_alpha") * g("rigid_body.l_alpha") / g("rigid_body.I")
    mu_c = g("rigid_body.mu_c")
    if mu_c is None:
        mu_c = g("rigid_body.T_c") * g("rigid_body.l_c") / g("rigid_body.I")
    M = g("rigid_body.M")
    inertia = g("rigid_body.I")
    if inertia is None and M is not None and g("rigid_body.T_c") is not None:
        inertia = g("rigid_body.T_c") * g("rigid_body.l_c") / mu_c
    fa_m = tc_m = None
    if M is not None:
        fa, l_alpha = g("rigid_body.F_alpha"), g("rigid_body.l_alpha")
        if fa is not None:
            fa_m = fa / M
        elif l_alpha is not None:
            fa_m = mu_alpha * inertia / (l_alpha * M)
        tc_m = g("rigid_body.T_c") / M
    return SimpleNamespace(mu_alpha=mu_alpha, mu_c=mu_c, Fa_M=fa_m, Tc_M=tc_m, I=inertia, M=M,
                           V=g("rigid_body.V"), A_x=g("rigid_body.A_x"),
                           l_c=g("rigid_body.l_c"), T_c=g("rigid_body.T_c"),
                           T_f=g("rigid_body.T_f"))


def slosh_coefficients(p, name, pendulum):
    """Spring-mass-couple form of a slosh mode (eq 184, Table 8).

    A pendulum (hinge l, length L) is the spring-mass with the mass
    responding to the lateral acceleration at station ``x_q = l - L`` and
    its spring force acting on the vehicle at ``x_f = l`` (Table 8 with
    l_ls = l - L, m'_q = 0, m'_z = L K).

    Returns
    -------
    SimpleNamespace
        M, K = M omega^2, c = 2 zeta omega M, omega, zeta, x_q, x_f.
    """
    g = lambda key: p[f"slosh.{name}.{key}"]
    M, omega, zeta = g("M"), g("omega"), g("zeta")
    K = M * omega**2
    if pendulum:
        x_q = g("l") - g("L")
        x_f = g("l")
    else:
        x_q = g("l_s") + g("m_q") / M
        x_f = g("l_s") + g("m_z") / K
    return SimpleNamespace(M=M, K=K, c=2 * zeta * omega * M, omega=omega, zeta=zeta, x_q=x_q, x_f=x_f)


def bending_coefficients(p, name):
    """Modal parameters of bending mode ``name`` (Tables 5 and 6, eqs 125-128)."""
    keys = ("omega", "zeta", "m", "phi_T", "sigma_T", "sigma_PG", "sigma_RG", "phi_a")
    return SimpleNamespace(**{k: p[f"bending.{name}.{k}"] for k in keys})


def engine_coefficients(p, structure):
    """Engine inertia terms of eqs 125-127 (zero without tail-wags-dog)."""
    if not structure.tail_wags_dog:
        zero = np.zeros_like(p["autopilot.K_A"])
        return SimpleNamespace(M_R=zero, l_R=zero, I_R=zero, on=False)
    return SimpleNamespace(M_R=p["actuator.M_R"], l_R=p["actuator.l_R"], I_R=p["actuator.I_R"], on=True)
