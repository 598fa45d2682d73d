"""``dispersion analyze SCENARIO``: nominal stability of every flight condition."""
import json
import sys


def register(sub):
    p = sub.add_parser("analyze", help="nominal stability analysis of a scenario",
                       description="Roots by mode, gain/phase margins, Nyquist count, vehicle transfer "
                                   "function and zones of exclusion of each flight condition.")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--condition", help="analyse only this flight condition")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(run=run)


def run(args):
    from dispersion.scenario import read_scenario
    from dispersion.stability.nominal import analyze_scenario

    scenario = read_scenario(args.scenario)
    doc = analyze_scenario(scenario, args.condition)
    if args.json:
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print_report(doc)
    return 0


def _fmt(x, spec=".3f"):
    return "-" if x is None else format(x, spec)


def print_report(doc):
    from rich.console import Console
    from rich.table import Table

    console = Console(width=100)
    console.print(f"[bold]{doc['scenario']}[/bold]  ({doc['file']}, units {doc['units']}, "
                  f"sha256 {doc['content_hash'][:12]}, dispersion {doc['package_version']})")
    for c in doc["conditions"]:
        status = "[green]stable[/green]" if c["stable"] else "[red]UNSTABLE[/red]"
        console.rule(f"condition {c['name']}: {status}")
        if c["description"]:
            console.print(c["description"])
        t = Table("mode", "real", "imag", "freq [rad/s]", "damping", box=None)
        for r in c["roots"]:
            if r["imag"] >= 0:
                t.add_row(r["mode"], f"{r['real']:.4f}", f"{r['imag']:.4f}", f"{r['frequency']:.4f}", f"{r['damping']:.4f}")
        console.print(t)
        m, n, g = c["margins"], c["nyquist"], c["complex_gain_margin"]
        console.print(f"gain margin low  {_fmt(m['gain_margin_low_db'], '.2f')} dB at {_fmt(m['gain_margin_low_omega'])} rad/s   "
                      f"high {_fmt(m['gain_margin_high_db'], '.2f')} dB at {_fmt(m['gain_margin_high_omega'])} rad/s")
        console.print(f"phase margin {_fmt(m['phase_margin_deg'], '.2f')} deg at {_fmt(m['phase_margin_omega'])} rad/s   "
                      f"Nyquist: P = {n['open_loop_rhp_poles']}, N = {n['encirclements']}, "
                      f"Z = {n['closed_loop_rhp_roots']} ({'consistent' if n['consistent'] else 'INCONSISTENT'})")
        console.print(f"complex gain margin vs {g['zone']}: distance {_fmt(g['distance'])} at {_fmt(g['omega'])} rad/s")
        vt = c["vehicle_transfer"]
        fmtz = lambda zs: ", ".join(f"{a:.4g}{b:+.4g}j" if b else f"{a:.4g}" for a, b in zs) or "none"
        console.print(f"psi/xi: gain {vt['gain']:.5g}\n  poles {fmtz(vt['poles'])}\n  zeros {fmtz(vt['zeros'])}")
        for z in c["zone_of_exclusion"]:
            a, b, cc = z["ellipse_db_deg"]
            console.print(f"zone of exclusion, {z['mode']} root {z['root'][0]:.4f}{z['root'][1]:+.4f}j: "
                          f"{a:.4f} d^2 + {b:.4f} d phi + {cc:.4f} phi^2 = 1; "
                          f"+-{z['max_gain_db']:.2f} dB, +-{z['max_phase_deg']:.2f} deg")
            top = ", ".join(f"{r['parameter']} {100 * r['share']:.0f}%" for r in z["contributors"][:4])
            console.print(f"  largest contributors: {top}")
