"""An independent loads fly-through of scenarios/atlas_centaur_ascent.toml, for cross-checks.

Written from the monograph's equations (eq 1 with drift, eq 184 spring-mass slosh, Figure 2
autopilot with the eq 146 filter, eq 107 angle-of-attack load relief, section 3.2.2 integrator
limit) by a separate author without
reading dispersion/loads or dispersion/vehicle: it reads the TOML itself and integrates each
plane with classical fixed-step RK4. Only the sounding reader and the 50-m gridding come from
`dispersion` (dispersion.winds.formats.read_profiles, dispersion.winds.qc.to_grid).
At 1 ms its results change by less than 1.5e-4 when the step is doubled.
The moment coefficients are eq 4's per row, mu = force x arm / I, scaled by the flown condition's
stated value over its own force x arm / I where it states one (Table 1's mu_beta = 3.407 against
F_beta l_beta / I = 3.4189), so that at max-q it flies Table 1's coefficients (issue 20).

usage: python xfly.py SOUNDING [--dt 0.001] [--filter-state output|ccf]
"""
import argparse
import json
import math
import tomllib

import numpy as np

from dispersion.winds.formats import read_profiles
from dispersion.winds.qc import to_grid

from pathlib import Path

SCEN = str(Path(__file__).resolve().parents[2] / "scenarios" / "atlas_centaur_ascent.toml")
D2R = math.pi / 180.0
FT = 0.3048


class Scenario:
    def __init__(self, path=SCEN):
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
        asc = doc["ascent"]
        conds = {c["name"]: c for c in doc["condition"]}
        cond = conds[asc["condition"]]
        self.asc = asc
        tab = asc["table"]
        self.t = np.array(tab["t"], float)
        cols = {k: np.array(v, float) for k, v in tab.items() if k != "t"}
        self.slosh = []
        for s in cond["slosh"]:
            self.slosh.append(dict(name=s["name"], zeta=s["zeta"]))
        for st in asc["station"]:
            cols["A." + st["name"]] = np.array(st["A"], float)
            cols["B." + st["name"]] = np.array(st["B"], float)
        self.names = list(cols)
        self.idx = {n: i for i, n in enumerate(self.names)}
        self.P = np.column_stack([cols[n] for n in self.names])  # rows x cols
        self.stations = [(st["name"], st["allowable"]) for st in asc["station"]]
        self.S = asc["reference_area"]
        self.az = asc["azimuth_deg"] * D2R
        self.xi_lim = asc["engine_deflection_limit_deg"] * D2R
        self.int_lim = asc["integrator_limit_deg"] * D2R
        self.vmin = asc["min_velocity"]
        self.K_I = cond["autopilot"]["K_I"]
        relief = cond["autopilot"].get("load_relief", {})
        self.K_beta = relief.get("K_beta", 0.0) if relief.get("kind") == "angle_of_attack" else 0.0
        rb = cond["rigid_body"]
        scale = lambda mu, force, arm: (rb[mu] / (rb[force] * rb[arm] / rb["I"])
                                        if mu in rb and all(k in rb for k in (force, arm, "I")) else 1.0)
        self.k_alpha, self.k_c = scale("mu_alpha", "F_alpha", "l_alpha"), scale("mu_c", "T_c", "l_c")
        self.tau_c = cond["actuator"]["tau_c"]
        f = cond["autopilot"]["filter"]
        self.filters = [(-np.inf, f["num"], f["den"])]
        for fl in asc.get("filter", []):
            self.filters.append((fl["from_time"], fl["num"], fl["den"]))
        self.filters.sort(key=lambda x: x[0])
        # altitude Hermite: node values and slopes
        self.h = cols["altitude"]
        self.hd = cols["rigid_body.V"] * np.sin(cols["flight_path_angle_deg"] * D2R)
        # intervals with positive length
        self.iv = [k for k in range(len(self.t) - 1) if self.t[k + 1] > self.t[k]]
        self.iv_t0 = np.array([self.t[k] for k in self.iv])

    def interval(self, t, side_right=True):
        # interval k with t_k <= t < t_k+1 (for t at a duplicated time -> the later interval)
        j = np.searchsorted(self.iv_t0, t, side="right") - 1
        j = min(max(j, 0), len(self.iv) - 1)
        return self.iv[j]

    def params(self, t):
        k = self.interval(t)
        t0, t1 = self.t[k], self.t[k + 1]
        f = (t - t0) / (t1 - t0)
        row = self.P[k] + f * (self.P[k + 1] - self.P[k])
        return row

    def altitude(self, t):
        k = self.interval(t)
        t0, t1 = self.t[k], self.t[k + 1]
        hh = t1 - t0
        s = (t - t0) / hh
        h00 = 2 * s**3 - 3 * s**2 + 1
        h10 = s**3 - 2 * s**2 + s
        h01 = -2 * s**3 + 3 * s**2
        h11 = s**3 - s**2
        return h00 * self.h[k] + h10 * hh * self.hd[k] + h01 * self.h[k + 1] + h11 * hh * self.hd[k + 1]

    def filter_at(self, t):
        cur = self.filters[0]
        for f in self.filters:
            if t >= f[0]:
                cur = f
        return cur


class Wind:
    def __init__(self, path):
        prof = read_profiles(path)[0]
        self.h, self.u, self.v, _ = to_grid(prof)

    def at(self, h_ft):
        hm = h_ft * FT
        return np.interp(hm, self.h, self.u) / FT, np.interp(hm, self.h, self.v) / FT


# state layout per plane (index): 0 psi, 1 psidot, 2 v, 3 y(drift), 4..6 eta, 7..9 etadot,
# 10 xi, 11..13 filter (y, y', y'' of xi_c), 14 z(integral of error)
NS = 15


def make_rhs(sc, wind, filter_state="output"):
    I = sc.idx
    nsl = len(sc.slosh)
    zetas = np.array([s["zeta"] for s in sc.slosh])
    sl_names = [s["name"] for s in sc.slosh]

    def aux(t, X):
        """X shape (2, NS): plane 0 = pitch, 1 = yaw. Returns derivative and outputs."""
        p = sc.params(t)
        V = p[I["rigid_body.V"]]
        q = p[I["dynamic_pressure"]]
        gam = p[I["flight_path_angle_deg"]] * D2R
        F_a = q * sc.S * p[I["C_N_alpha"]]
        l_a = p[I["rigid_body.l_alpha"]]
        M = p[I["rigid_body.M"]]
        Iy = p[I["rigid_body.I"]]
        T_c = p[I["rigid_body.T_c"]]
        l_c = p[I["rigid_body.l_c"]]
        A_x = p[I["rigid_body.A_x"]]
        K_A = p[I["autopilot.K_A"]]
        K_R = p[I["autopilot.K_R"]]
        mu_a = sc.k_alpha * F_a * l_a / Iy
        mu_c = sc.k_c * T_c * l_c / Iy
        ms = np.array([p[I[f"slosh.{n}.M"]] for n in sl_names])
        om = np.array([p[I[f"slosh.{n}.omega"]] for n in sl_names])
        ls = np.array([p[I[f"slosh.{n}.l_s"]] for n in sl_names])
        K = ms * om**2
        C = 2 * zetas * om * ms
        h = sc.altitude(t)
        u, vn = wind.at(h)
        w_a = u * math.sin(sc.az) + vn * math.cos(sc.az)
        w_c = u * math.cos(sc.az) - vn * math.sin(sc.az)
        aw = np.array([w_a * math.sin(gam) / V, w_c / V])

        psi, r, v = X[:, 0], X[:, 1], X[:, 2]
        eta, etad = X[:, 4:4 + nsl], X[:, 7:7 + nsl]
        xi = X[:, 10]
        fy, fyd, fydd = X[:, 11], X[:, 12], X[:, 13]
        z = X[:, 14]
        alpha = psi - v / V + aw
        Fs = eta @ K + etad @ C        # sum spring+damper force on vehicle (2,)
        Ms = (eta * K + etad * C) @ ls
        psidd = mu_a * alpha + mu_c * xi + Ms / Iy
        yb = (F_a * alpha - T_c * xi + Fs) / M
        etadd = -(yb[:, None] + ls[None, :] * psidd[:, None]) - 2 * zetas * om * etad - om**2 * eta
        # eq 107: the angle-of-attack signal K_beta beta joins the attitude error ahead of K_A (s + K_I)/s
        K_b = p[I["autopilot.load_relief.K_beta"]] if "autopilot.load_relief.K_beta" in I else sc.K_beta
        e = -(psi + K_R * r + K_b * alpha)
        zlim = sc.int_lim / (K_A * sc.K_I)
        zd = e.copy()
        zd[(z >= zlim) & (e > 0)] = 0.0
        zd[(z <= -zlim) & (e < 0)] = 0.0
        uf = K_A * (e + sc.K_I * z)
        _, num, den = sc.filter_at(t)
        b = num[-1] / den[0]
        a1, a2, a3 = den[1] / den[0], den[2] / den[0], den[3] / den[0]
        fyddd = b * uf - a1 * fydd - a2 * fyd - a3 * fy
        xic = fy
        xil = np.clip(xic, -sc.xi_lim, sc.xi_lim)
        xid = (xil - xi) / sc.tau_c
        dX = np.zeros_like(X)
        dX[:, 0] = r
        dX[:, 1] = psidd
        dX[:, 2] = A_x * psi + yb
        dX[:, 3] = v
        dX[:, 4:4 + nsl] = etad
        dX[:, 7:7 + nsl] = etadd
        dX[:, 10] = xid
        dX[:, 11] = fyd
        dX[:, 12] = fydd
        dX[:, 13] = fyddd
        dX[:, 14] = zd
        bm = {}
        for name, allow in sc.stations:
            A = p[I["A." + name]]
            B = p[I["B." + name]]
            bm[name] = (A * q * alpha + B * xi, allow)
        if hasattr(sc, "V_out"):   # diagnostic hook (xhold.py): output alpha with another V, plant unchanged
            Vo = sc.V_out(t)
            wn = np.array([w_a * math.sin(gam), w_c])
            alpha = psi + (wn - v) / Vo
            for name, allow in sc.stations:
                bm[name] = (p[I["A." + name]] * q * alpha + p[I["B." + name]] * xi, allow)
        out = dict(alpha=alpha, q=q, xi=xi, h=h, bm=bm, zlim=zlim, z=z, xic=xic)
        return dX, out

    return aux


def start_time(sc):
    V = sc.P[:, sc.idx["rigid_body.V"]]
    for k in range(len(sc.t) - 1):
        if V[k] < sc.vmin <= V[k + 1]:
            return sc.t[k] + (sc.vmin - V[k]) / (V[k + 1] - V[k]) * (sc.t[k + 1] - sc.t[k])
    raise ValueError


def fly(sounding, dt=1e-3, filter_state="output", verbose=False):
    sc = Scenario()
    wind = Wind(sounding)
    aux = make_rhs(sc, wind, filter_state)
    t0 = start_time(sc)
    tend = sc.t[-1]
    # breakpoints: filter switch times, gain step times
    bps = sorted(set([f[0] for f in sc.filters if np.isfinite(f[0]) and t0 < f[0] < tend] +
                     [sc.t[k] for k in range(1, len(sc.t)) if sc.t[k] == sc.t[k - 1]] ))
    edges = [t0] + bps + [tend]
    X = np.zeros((2, NS))
    res = dict(qa=-1, alpha=np.zeros(2), alpha_c=0, xi=np.zeros(2), xi_c=0,
               bm={n: 0.0 for n, _ in sc.stations}, bm_t={n: 0.0 for n, _ in sc.stations},
               int_limited=False, xi_limited=False)

    def record(t, X, o=None):
        if o is None:
            _, o = aux(t, X)
        a = o["alpha"]
        qa = o["q"] * math.hypot(a[0], a[1]) / D2R
        if qa > res["qa"]:
            res["qa"], res["qa_t"], res["qa_h"] = qa, t, o["h"]
            res["qa_plane"] = o["q"] * np.abs(a) / D2R
        res["alpha"] = np.maximum(res["alpha"], np.abs(a))
        res["alpha_c"] = max(res["alpha_c"], math.hypot(*a))
        res["xi"] = np.maximum(res["xi"], np.abs(o["xi"]))
        res["xi_c"] = max(res["xi_c"], math.hypot(*o["xi"]))
        res.setdefault("qa_pl_max", np.zeros(2))
        res["qa_pl_max"] = np.maximum(res["qa_pl_max"], o["q"] * np.abs(a) / D2R)
        for n, (bmv, allow) in o["bm"].items():
            r = math.hypot(bmv[0], bmv[1]) / allow
            if r > res["bm"][n]:
                res["bm"][n], res["bm_t"][n] = r, t
        if np.any(np.abs(o["z"]) >= o["zlim"] * (1 - 1e-9)):
            res["int_limited"] = True
        if np.any(np.abs(o["xic"]) > sc.xi_lim):
            res["xi_limited"] = True

    for a, b in zip(edges[:-1], edges[1:]):
        n = max(1, int(math.ceil((b - a) / dt - 1e-9)))
        h = (b - a) / n
        # evaluate just inside the segment so that the segment's params/filter apply
        eps = 1e-12
        for i in range(n):
            t = a + i * h
            te = t + eps if i == 0 else t
            tb = t + h - eps if i == n - 1 else t + h
            k1, o1 = aux(te, X)
            record(te, X, o1)
            k2, _ = aux(t + h / 2, X + h / 2 * k1)
            k3, _ = aux(t + h / 2, X + h / 2 * k2)
            k4, _ = aux(tb, X + h * k3)
            X = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            # integrator clamp
            p = sc.params(tb)
            zlim = sc.int_lim / (p[sc.idx["autopilot.K_A"]] * sc.K_I)
            X[:, 14] = np.clip(X[:, 14], -zlim, zlim)
        record(b - eps, X)
    res["drift"] = X[:, 3].copy()
    res["t0"] = t0
    res["final"] = X
    return res


def summary(res):
    return {
        "max_q_alpha": res["qa"],
        "max_q_alpha_altitude": res["qa_h"],
        "max_q_alpha_time": res["qa_t"],
        "max_q_alpha_plane": {"pitch": res["qa_pl_max"][0], "yaw": res["qa_pl_max"][1]},
        "max_alpha": res["alpha_c"] / D2R,
        "max_alpha_plane": {"pitch": res["alpha"][0] / D2R, "yaw": res["alpha"][1] / D2R},
        "max_engine_deflection": res["xi_c"] / D2R,
        "max_engine_deflection_plane": {"pitch": res["xi"][0] / D2R, "yaw": res["xi"][1] / D2R},
        "bending_moment_ratio": dict(res["bm"]),
        "bending_moment_ratio_time": dict(res["bm_t"]),
        "drift": {"pitch": res["drift"][0], "yaw": res["drift"][1]},
        "integrator_limited": res["int_limited"],
        "engine_limited": res["xi_limited"],
        "start_time": res["t0"],
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("sounding")
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--out")
    a = ap.parse_args()
    s = summary(fly(a.sounding, a.dt))
    txt = json.dumps(s, indent=1, default=float)
    print(txt)
    if a.out:
        open(a.out, "w").write(txt)
