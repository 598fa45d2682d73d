"""Nominal analysis of every flight condition of a scenario (``dispersion analyze``).

Roots by mode, margins, the Nyquist count, the vehicle transfer function
psi/xi and, where the scenario gives tolerances, the statistical zone of
exclusion of each oscillatory mode, as one JSON-ready document.
"""
import numpy as np

from dispersion import __version__
from dispersion.sampling.distributions import variates
from dispersion.scenario.load import parameter_dimension
from dispersion.errors import ModelError
from dispersion.stability.analysis import ineffective_variates, stability_analysis, statistical_zone
from dispersion.vehicle.parameters import batch_parameters
from dispersion.vehicle.transfer import vehicle_transfer


def _pair(z):
    return [float(np.real(z)), float(np.imag(z))]


def _num(x):
    x = float(x)
    return None if not np.isfinite(x) else x


def _file_units(scenario, path, partner):
    """Factor from SI to file units of a variate (a product for end-to-end ones)."""
    f = scenario.units.factor(parameter_dimension(path))
    # SI value = file value * f; a sensitivity d/dx scales by f, a sigma by 1/f
    if partner is not None:
        f *= scenario.units.factor(parameter_dimension(partner))
    return f


def analyze_condition(scenario, name):
    """Nominal analysis of condition ``name``.

    Returns
    -------
    dict
        Keys ``name``, ``stable``, ``roots``, ``margins``, ``nyquist``,
        ``complex_gain_margin``, ``vehicle_transfer``, ``zone_of_exclusion``.
        Roots, frequencies and margins do not depend on the unit system;
        sigmas and sensitivities are in the scenario file's units.
    """
    cond = scenario.condition(name)
    p = batch_parameters(cond, 1)
    res = stability_analysis(cond.structure, p)
    roots = [{"mode": res.roots.names[k], "real": float(z.real), "imag": float(z.imag),
              "frequency": float(abs(z)), "damping": float(-z.real / abs(z)) if abs(z) > 0 else 1.0}
             for z, k in zip(res.roots.values[0], res.roots.labels[0])]
    m = res.margins
    tf = vehicle_transfer(cond.structure, p)
    zones = []
    var = variates(scenario.tolerances, cond, scenario.units)
    idle = ineffective_variates(cond, var)
    if idle:
        raise ModelError(f"{scenario.path}: tolerances.{idle[0]}: has no effect in condition {cond.name!r} "
                         "(the model does not use this parameter there); remove it or change the condition")
    if var:
        for mode in dict.fromkeys(res.roots.names):
            if mode in ("actuator", "integrator", "filter", "rate_gyro"):
                continue
            root = res.roots.mode(mode)[0]
            if not np.isfinite(root) or root.imag <= 0:
                continue
            z = statistical_zone(cond, var, mode, scenario.correlations, root=complex(root))
            e = z.ellipse
            by_name = {v.name: v for v in var}
            contributors = []
            for row in z.contributors():
                v = by_name[row["parameter"]]
                f = _file_units(scenario, v.path, v.partner)
                contributors.append({**row, "g": row["g"] * f, "h": row["h"] * f, "sigma": row["sigma"] / f})
            zones.append({
                "mode": mode, "root": _pair(root), "sigma_u2": z.sigma_u2, "sigma_v2": z.sigma_v2,
                "mu_uv": z.mu_uv, "gamma_deg": z.gamma_deg,
                "sigma_w2": z.principal_variances[0], "sigma_z2": z.principal_variances[1],
                "ellipse_db_deg": [e.a, e.b, e.c], "max_gain_db": e.max_gain_db,
                "max_phase_deg": e.max_phase_deg, "contributors": contributors})
    return {
        "name": cond.name,
        "description": cond.description,
        "stable": bool(res.stable[0]),
        "roots": roots,
        "margins": {
            "gain_margin_low_db": _num(m.gain_margin_low_db[0]),
            "gain_margin_low_omega": _num(m.gain_margin_low_omega[0]),
            "gain_margin_high_db": _num(m.gain_margin_high_db[0]),
            "gain_margin_high_omega": _num(m.gain_margin_high_omega[0]),
            "phase_margin_deg": _num(m.phase_margin_deg[0]),
            "phase_margin_omega": _num(m.phase_margin_omega[0]),
        },
        "nyquist": {
            "open_loop_rhp_poles": int(res.open_loop_rhp_poles[0]),
            "encirclements": int(res.encirclements[0]),
            "closed_loop_rhp_roots": int(res.closed_loop_rhp_roots[0]),
            "consistent": bool(res.nyquist_consistent[0]),
        },
        "complex_gain_margin": {"zone": "eq79 (+-6 dB, +-30 deg)",
                                "distance": _num(res.complex_gain_margin[0]),
                                "omega": _num(res.complex_gain_margin_omega[0])},
        "vehicle_transfer": {"output": "psi", "input": "xi",
                             "poles": [_pair(z) for z in tf.poles[0]],
                             "zeros": [_pair(z) for z in tf.zeros[0]],
                             "gain": float(np.real(tf.gain[0]))},
        "zone_of_exclusion": zones,
    }


def analyze_scenario(scenario, condition=None):
    """:func:`analyze_condition` of one or all conditions, with provenance."""
    names = [condition] if condition else list(scenario.conditions)
    return {
        "scenario": scenario.name, "file": scenario.path, "content_hash": scenario.content_hash,
        "units": scenario.units.name, "package_version": __version__,
        "conditions": [analyze_condition(scenario, n) for n in names],
    }
