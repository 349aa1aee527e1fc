"""The Monte Carlo ``report.md``: the paper's published dispersion figures beside this run's."""

from __future__ import annotations

from . import loads

# Cao & Wei (2020), 1000 Monte Carlo runs (the paper, sec. 3.1.2, Figures 9-14)
PAPER = {"cep_m": 779.05, "north_cep_m": 794.55, "north_mean_m": 300.0, "north_std_m": 1084.0,
         "east_cep_m": 115.29, "east_mean_m": 3.0, "east_std_m": 153.0, "miss_mean_m": 892.50,
         "miss_std_m": 641.20, "miss_max_m": 2000.0, "aoa_share_below_20deg": 0.90}


def _fmt(v, pct=False) -> str:
    if v is None:
        return "n/a"
    return f"{100 * v:.1f} %" if pct else f"{v:.2f}"


def _p(v) -> str:
    return "n/a" if v is None else f"{v:.3g}"


def report(s: dict) -> str:
    """Markdown report: the paper's published Monte Carlo figures beside this run's."""
    md, no, ea, aoa = s["miss_distance"], s["north"], s["east"], s["aoa_at_ejection"]
    rows = [("CEP (median miss distance), m", PAPER["cep_m"], s["cep_m"]),
            ("longitudinal (north) CEP, m", PAPER["north_cep_m"], no["cep_m"]),
            ("longitudinal mean dx, m", PAPER["north_mean_m"], no["mean_m"]),
            ("longitudinal std dx, m", PAPER["north_std_m"], no["std_m"]),
            ("lateral (east) CEP, m", PAPER["east_cep_m"], ea["cep_m"]),
            ("lateral mean dz, m", PAPER["east_mean_m"], ea["mean_m"]),
            ("lateral std dz, m", PAPER["east_std_m"], ea["std_m"]),
            ("miss distance mean, m", PAPER["miss_mean_m"], md["mean_m"]),
            ("miss distance std, m", PAPER["miss_std_m"], md["std_m"]),
            ("miss distance max, m", PAPER["miss_max_m"], md["max_m"])]
    lines = [f"# Monte Carlo landing dispersion: {s['scenario']}", "",
             f"{s['n']} samples (seed {s['seed']}), {s['n_failed']} failed. The nominal, undisturbed flight lands at "
             f"north {s['nominal_landing']['north_m']:.1f} m, east {s['nominal_landing']['east_m']:.1f} m from the "
             "release point; miss distances are measured from there.", "",
             "| quantity | Cao & Wei 2020 (1000 runs) | this run |", "|---|---:|---:|"]
    lines += [f"| {q} | {'about ' if 'max' in q else ''}{_fmt(p)} | {_fmt(o)} |" for q, p, o in rows]
    share = aoa.get("share_below_threshold")
    lines.append(f"| angle of attack at ejection below 20 deg | about 90 % | {_fmt(share, pct=True)} |")
    normal = []
    for ax in ("north", "east"):
        nt = s[ax]["normality"]
        normal.append(f"{ax} could not be tested ({nt.get('reason') or s[ax].get('reason')})" if nt.get("shapiro_p") is None
                      else f"{ax} {'passes' if nt.get('normal') else 'fails'} (Shapiro-Wilk p = {_p(nt['shapiro_p'])}, "
                           f"D'Agostino-Pearson p = {_p(nt.get('dagostino_p'))}, Anderson-Darling A2 = "
                           f"{_fmt(nt.get('anderson_stat'))}, Lilliefors p = {_p(nt.get('ks_lilliefors_p'))}, "
                           f"Jarque-Bera p = {_p(nt.get('jarque_bera_p'))})")
    lo_hi = s["cep_estimates"]["empirical_ci95_m"]
    ci = f"[{_fmt(lo_hi[0])}, {_fmt(lo_hi[1])}]" if lo_hi else "n/a"
    ce = s["cep_estimates"]
    lines += ["", "The paper does not list its vehicle's inputs or its dispersion magnitudes, so our scenario uses "
              "plausible values (see the comments in the scenario file) and differences from the paper are expected; "
              "compare the size and shape of the dispersion, not the digits.",
              "The paper reports that both landing coordinates pass normality checks; here, with every test at the "
              f"5 % level, {normal[0]} and {normal[1]}.",
              f"Other CEP estimates: bootstrap 95 % interval of the empirical CEP {ci} m, "
              f"Rayleigh {_fmt(ce['rayleigh_m'])} m, RAND-234 {_fmt(ce['rand234_m'])} m, exact CEP of the fitted "
              f"bivariate normal {_fmt(ce['bivariate_normal_exact_m'])} m."]
    if aoa.get("event"):
        lines.append(f"The angle of attack is taken at event `{aoa['event']}`; it exceeds 80 deg in "
                     f"{_fmt(aoa.get('share_above_80deg'), pct=True)} of the samples.")
    for out_name, label in (("miss_distance_m", "miss distance"), ("peak_force_n", "peak canopy force")):
        rank = s["sensitivity"].get("outputs", {}).get(out_name, {}).get("ranking", [])[:3]
        if rank:
            top = ", ".join(f"`{r['input']}` (first-order index {_fmt(r['first_order_index'])})" for r in rank)
            lines.append(f"The factors with the largest effect on the {label} are {top}.")
    if s["n_failed"]:
        lines.append("Failed samples: " + "; ".join(f"{k}: {v}" for k, v in s["failures"].items()) + ".")
    lines += loads.markdown(s.get("design_loads"))
    return "\n".join(lines) + "\n"
