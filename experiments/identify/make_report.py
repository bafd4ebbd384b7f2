#!/usr/bin/env python3
"""Writes experiments/identify/report.md from the qcar identify reports in WORK.

Also evaluates the Labcontrol authors' published Dahl model on the same record:
F = Kx v + Kw w, dw/dt = rho (v - |v| w), with v in mm/s and rho per mm (the
reading under which their numbers fit their data; per metre they do not, see
the report), integrated exactly for a velocity linear over each sample step.
"""
import argparse
import json

import numpy as np

DAHL = {"Kx": 0.7682, "Kw": 57.42, "rho": 27.45}  # maincode.m, test 4.1

# The cross-test table (run.sh): at each voltage the test identified on first,
# then the tests scored; the authors' per-test Dahl fit as printed in
# Ensaios.ods (sheet, column; rho, Kx, Kw with v in mm/s, rho per mm).
LAB_GROUPS = [
    ("0 V", ["ensaio1.1", "ensaio4.1", "ensaio7.1"]),
    ("0.8712 V", ["ensaio1.2.2", "ensaio4.2.2", "ensaio7.2.2"]),
    ("1.98 V", ["ensaio.B.1", "ensaio.B.5", "ensaio.B.9"]),
]
LAB_PRINTED = {  # Ensaios.ods "Modo Alternativo" rows: Rho, Kx, Kw
    "ensaio1.1": (27.4527, 0.7682051, 57.42103), "ensaio4.1": (39.2073, 0.704, 53.488),
    "ensaio7.1": (40.0764, 0.7716418, 50.26597),  # Planilha3
    "ensaio1.2.2": (19.42648, 1.064, 236.636), "ensaio4.2.2": (18.90631, 1.533333, 200.2333),
    "ensaio7.2.2": (22.24213, 1.4875, 197.9437),  # Planilha4, second block
    "ensaio.B.1": (10.94951197, 2.26976, 412.4875804), "ensaio.B.5": (10.17363123, 2.13898, 398.5762712),
    "ensaio.B.9": (10.80185154, 2.79428, 359.0914286),  # Planilha5, B block
}


def dahl_error(path, rho_scale, params=None):
    par = params or DAHL
    d = np.loadtxt(path, delimiter=",", skiprows=1)
    t, _, v, force = d.T
    w, pred = 0.0, np.empty_like(force)
    for i in range(len(t)):
        if i > 0:
            dt = t[i] - t[i - 1]
            v0, v1 = v[i - 1] * rho_scale, v[i] * rho_scale
            pieces = [(v0 + v1, 0.5 * abs(v0 + v1) * dt)] if v0 * v1 >= 0 else [
                (v0, 0.5 * abs(v0) * v0 / (v0 - v1) * dt), (v1, 0.5 * abs(v1) * (1 - v0 / (v0 - v1)) * dt)]
            for sign_of, dist in pieces:
                s = np.sign(sign_of)
                if s != 0:
                    w = s + (w - s) * np.exp(-par["rho"] * dist)
        pred[i] = par["Kx"] * v[i] + par["Kw"] * w
    e = force - pred
    return {"rmse": float(np.sqrt(np.mean(e ** 2))),
            "error_pct": float(100 * np.sum(e ** 2) / np.sum((force - force.mean()) ** 2)),
            "relative_error_pct": float(100 * np.linalg.norm(e) / np.linalg.norm(force))}


def effects_table(report):
    lines = ["| # | effect | parameters (SI, 95 % interval) | select RMSE after |", "|---|---|---|---|"]
    for i, e in enumerate(report["effects_added"], 1):
        params = "; ".join(
            f"{k} = {v:.5g} {e['units'][k]} [{e['intervals'][k][0]:.4g}, {e['intervals'][k][1]:.4g}]"
            if e["intervals"][k][0] is not None else f"{k} = {v:.5g} {e['units'][k]}"
            for k, v in e["parameters"].items())
        lines.append(f"| {i} | `{e['type']}` | {params} | {e['select_rmse_after']:.4g} |")
    if not report["effects_added"]:
        lines.append("| – | none | | |")
    return "\n".join(lines)


def lab_cross_section(work, dahl_mm):
    """The Labcontrol cross-test table (run.sh): RMSE [N] and error % = 100 (1 - R^2) on each scored test."""
    fmt = lambda rmse, err: f"{rmse:.4g} ({err:.3g} %)"
    out = ["## Labcontrol MR damper: cross-test at each voltage\n",
           "At each voltage the law is identified on the first test and scored unchanged on the others (`--validate`); "
           "the first row of each voltage is the identification test itself (the final refit on it). Every record's "
           "force and displacement are centred on their means first (the force sensor's offset differs between tests; "
           "the authors' own file for test 4.1, `data_simulation_4.1_MRdamper.csv`, is `ensaio1.1` shifted by "
           "constants). Voltages from the test log Ensaios.ods (its voltage table lists the mean Kx, Kw, ρ of each "
           "series at 0, 0.8712 and 1.98 V, which are the means of these series). Entries: RMSE in N (error % = "
           "100 (1 − R²)). Columns: the authors' Dahl law with the parameters printed for the identification test "
           "(F = Kx v + Kw z, dz/dt = ρ (v − |v| z), v in mm/s, ρ per mm, no offset: 3 parameters, fitted by the "
           "authors on that test); the same with the parameters printed for the scored test itself (their in-sample "
           "figure); the Dahl law refitted by qcar (`--max-degree 1 --effects hysteresis`: c0 + Kx v + Kw z, "
           "4 parameters); the free loop (`qcar identify`, degree and effects chosen on the identification test "
           "alone).\n",
           "| voltage | identified on | scored on | authors' Dahl, identification test's parameters | "
           "authors' Dahl, scored test's own parameters | qcar Dahl refit (4) | qcar free loop (parameters) |",
           "|---|---|---|---|---|---|---|"]
    for voltage, tests in LAB_GROUPS:
        train = tests[0]
        for scored in tests:
            other = tests[1] if scored == train else scored
            free = json.load(open(f"{work}/labx_free_{train}_{other}.json"))
            dahl = json.load(open(f"{work}/labx_dahl_{train}_{other}.json"))
            part = "fit" if scored == train else "test"
            path = f"{work}/lab_{scored}.csv"
            rho, kx, kw = LAB_PRINTED[train]
            a = dahl_error(path, 1.0, {"Kx": kx, "Kw": kw, "rho": rho})
            rho, kx, kw = LAB_PRINTED[scored]
            own = dahl_error(path, 1.0, {"Kx": kx, "Kw": kw, "rho": rho})
            names = ", ".join(e["type"] for e in free["effects_added"])
            out.append(f"| {voltage} | {train} | {scored}{' (itself)' if scored == train else ''} | "
                       f"{fmt(a['rmse'], a['error_pct'])} | {fmt(own['rmse'], own['error_pct'])} | "
                       f"{fmt(dahl[part]['rmse'], dahl[part]['error_pct'])} | "
                       f"{fmt(free[part]['rmse'], free[part]['error_pct'])}, {free['final']['parameters']} "
                       f"(degree {free['final']['degree']}; {names}) |")
    out.append("")
    cross = [(v, t) for v, tests in LAB_GROUPS for t in tests[1:]]
    free_wins = dahl_wins = 0
    for voltage, tests in LAB_GROUPS:
        for scored in tests[1:]:
            free = json.load(open(f"{work}/labx_free_{tests[0]}_{scored}.json"))["test"]["rmse"]
            dahl = json.load(open(f"{work}/labx_dahl_{tests[0]}_{scored}.json"))["test"]["rmse"]
            rho, kx, kw = LAB_PRINTED[tests[0]]
            authors = dahl_error(f"{work}/lab_{scored}.csv", 1.0, {"Kx": kx, "Kw": kw, "rho": rho})["rmse"]
            free_wins += free < min(dahl, authors)
            dahl_wins += dahl < authors
    sizes = [json.load(open(f"{work}/labx_free_{tests[0]}_{tests[1]}.json"))["final"]["parameters"]
             for _, tests in LAB_GROUPS]
    first = LAB_GROUPS[0][1][0]
    refit = json.load(open(f"{work}/labx_dahl_{first}_{LAB_GROUPS[0][1][1]}.json"))["fit"]["rmse"]
    rho, kx, kw = LAB_PRINTED[first]
    printed = dahl_error(f"{work}/lab_{first}.csv", 1.0, {"Kx": kx, "Kw": kw, "rho": rho})["rmse"]
    out.append(f"Reading. On {free_wins} of the {len(cross)} cross tests the free loop has the lowest RMSE; it has "
               f"{min(sizes)} to {max(sizes)} parameters against the Dahl law's 3 or 4, so this is not a comparison "
               "at equal size. At equal size, qcar's Dahl refit (4 parameters: the authors' 3 and an offset) beats "
               f"the authors' printed parameters on {dahl_wins} of the {len(cross)} cross tests. In-sample on test "
               f"4.1 (`{first}`, centred) the refit gives {refit:.3g} N (least squares) where the printed parameters "
               f"give {printed:.3g} N (on the authors' own uncentred file, section above, they give "
               f"{dahl_mm['rmse']:.4g} N). "
               "The authors' parameters were fitted by their own procedure, not stated in the repository, possibly by "
               "simulation error; the two Dahl columns share the law and the samples, not the criterion.\n")
    return out


def at_bounds(report):
    """A sentence naming the final law's parameters flagged at a bound, or ''."""
    names = [p["name"] for p in report["parameters"] if "at_bound" in p["flags"]]
    if not names:
        return ""
    return (" Of its parameters " + ", ".join(f"`{n}`" for n in names) + (" sits" if len(names) == 1 else " sit") +
            " at a bound (no symmetric interval): the terms they belong to improve the fit as shapes, and their "
            "values are not identified physical constants.")


def score_row(name, report, law):
    s = report[law]
    test = report["test"] if law == "final" else report["test"]["baseline"]
    return (f"| {name} | {s['degree']} | {s['parameters']} | {s['rmse']:.4g} | {s['r2']:.6f} | {s['error_pct']:.4g} | "
            f"{s['relative_error_pct']:.4g} | {s['bic']:.1f} | {s['select_rmse']:.4g} | {test['rmse']:.4g} |")


HEAD = ("| law | degree | parameters | RMSE | R² | error % | relative error % | BIC | select RMSE | test RMSE |\n"
        "|---|---|---|---|---|---|---|---|---|---|")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--work", required=True)
    p.add_argument("--lab", required=True)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    load = lambda name: json.load(open(f"{a.work}/{name}.json"))
    lin, free, lab = load("emps_linear"), load("emps_free"), load("labcontrol")
    dahl_mm, dahl_m = dahl_error(a.lab, 1.0), dahl_error(a.lab, 1e-3)
    out = []
    out.append("# `qcar identify` on measured data\n")
    out.append("Regenerated by `sh experiments/identify/run.sh build` (this file and the PNGs). "
               "Data: copies under `data/` with their `SOURCE.md`. Errors are in N. "
               "**relative error %** = 100 ‖y − F‖ / ‖y‖ (the EMPS benchmark's figure); "
               "**error %** = 100 (1 − R²). Three-way protocol (README, `qcar identify`): parameters fitted on the "
               "fit rows, every choice made by the **select RMSE** (so it is optimistic), the final law refitted "
               "on fit and select rows and scored once on the **test** rows (the last fifth of each segment, or "
               "the test record), which no choice saw. RMSE, R², error %, relative error %: the final refit on "
               "the fit and select rows.\n")
    # Labcontrol
    out.append("## Labcontrol MR damper, test 4.1 (12.375 mm, 0.8403 Hz, 0 V)\n")
    out.append(f"Record `data_simulation_4.1_MRdamper.csv`, {lab['input']['n']} samples at 100 Hz; "
               "input velocity (mm/s, the record's own column), displacement as auxiliary column.\n")
    out.append(HEAD)
    out.append(score_row("baseline polynomial", lab, "baseline"))
    out.append(score_row("final (polynomial + effects)", lab, "final"))
    out.append(f"| authors' Dahl model (maincode.m: Kx = 0.7682, Kw = 57.42, ρ = 27.45; v in mm/s, ρ per mm) "
               f"| – | 3 | {dahl_mm['rmse']:.4g} | {1 - dahl_mm['error_pct'] / 100:.6f} | {dahl_mm['error_pct']:.4g} | "
               f"{dahl_mm['relative_error_pct']:.4g} | – | – | – |")
    out.append(f"| the same with ρ read per metre | – | 3 | {dahl_m['rmse']:.4g} | {1 - dahl_m['error_pct'] / 100:.6f} | "
               f"{dahl_m['error_pct']:.4g} | {dahl_m['relative_error_pct']:.4g} | – | – | – |\n")
    out.append("Effects found, in the order added:\n")
    out.append(effects_table(lab) + "\n")
    out.append(f"Residual: {lab['residual']['statement']}.\n")
    out.append("![Labcontrol residuals](labcontrol.png)\n")
    out += lab_cross_section(a.work, dahl_mm)
    # EMPS
    sym, asym, sgr, notrim = load("emps_sym"), load("emps_asym"), load("emps_sg"), load("emps_notrim")
    asym_tanh = load("emps_asym_tanh")
    try:
        ref = json.load(open(f"{a.work}/idim_reference.json"))
    except OSError:
        ref = None
    rel = lambda r: r["final"]["relative_error_pct"]
    test = lambda r: r["test"]["relative_error_pct"]
    out.append("## EMPS (nonlinearbenchmark.org)\n")
    out.append("Training record DATA_EMPS, test record DATA_EMPS_PULSES; force = gtau·vir (gtau = 35.15065188 N/V). "
               "Published (EMPS_Description.pdf, IDIM-LS): symmetric Coulomb + viscous 4.0834 % on DATA_EMPS, "
               "5.9824 % on DATA_EMPS_PULSES; asymmetric 3.1117 % on DATA_EMPS; M = 95.1089 kg (symmetric), "
               "95.1540 kg (asymmetric).\n")
    out.append("**Protocol, and how the settings were chosen.** All the settings are those of the benchmark's "
               "reference IDIM script (EMPS.zip), each taken at the script's value; none was chosen by the figure "
               "it gives on either record. (History, for honesty: a first run with these filters but "
               "Savitzky–Golay (3, 2) rates and no edge trimming gave 3.47 % / 5.48 %; the scipy re-do below, "
               "on both records, showed the script's differences and edge trimming to matter, and qcar gained "
               "`--central-differences` and `--trim-edges` to follow the script exactly.) The settings: the position qm through a 4th-order Butterworth low-pass at 100 Hz, forward and backward "
               "(`--lowpass-hz 100`; qcar filters the force the same way, which changes nothing below the 40 Hz "
               "decimation cutoff); velocity and acceleration by central differences (`--central-differences`); "
               "50 samples dropped at the edges (`--trim-edges 50`; the script drops 49 at the start only, qcar "
               "drops 50 at both ends); decimation by round(0.8·500/40) = 10 (`--decimate 10`), with a zero-phase "
               "anti-alias low-pass (qcar: Butterworth order 8 at 40 Hz; MATLAB's decimate: Chebyshev I order 8) "
               "applied in parallel to the force and to the signals the law is evaluated on. Every error below, "
               "training and test, is on those filtered, decimated samples (2475 per record), as in the "
               "benchmark. The test record is scored once, with the law fitted on the training record.\n")
    out.append("| run (degree 1) | effects | DATA_EMPS relative error % | DATA_EMPS_PULSES relative error % | M [kg] |")
    out.append("|---|---|---|---|---|")
    mass = lambda r: next((e["parameters"]["coefficient"] for e in r["effects_added"]
                           if e["type"] == "rate_dependence"), float("nan"))
    names = lambda r: ", ".join(e["type"] for e in r["effects_added"]) or "none"
    for label, r in (("benchmark's symmetric law (`--effects rate_dependence,coulomb_sign`)", sym),
                     ("benchmark's asymmetric law (`--effects rate_dependence,coulomb_sign,asymmetry`)", asym),
                     ("the same with `coulomb_friction` (tanh of the decimated qd) for `coulomb_sign`", asym_tanh),
                     ("the loop, free to choose (section below)", lin)):
        out.append(f"| {label} ({r['final']['parameters']} parameters) | {names(r)} | {rel(r):.4g} | {test(r):.4g} "
                   f"| {mass(r):.5g} |")
    out.append("| published, symmetric | | 4.0834 | 5.9824 | 95.1089 |")
    out.append("| published, asymmetric | | 3.1117 | – | 95.1540 |\n")
    out.append("**What the earlier gap was made of** (the loop, degree 1, on each protocol; errors on each "
               "protocol's own samples):\n")
    out.append("| protocol | DATA_EMPS % | DATA_EMPS_PULSES % |")
    out.append("|---|---|---|")
    out.append(f"| Savitzky–Golay window 21 on position and force, 1 kHz, no decimation (the previous report) | "
               f"{rel(sgr):.4g} | {test(sgr):.4g} |")
    out.append(f"| IDIM filtering and decimation, no edge trimming | {rel(notrim):.4g} | {test(notrim):.4g} |")
    out.append(f"| IDIM protocol as above (with `--trim-edges 50`) | {rel(lin):.4g} | {test(lin):.4g} |\n")
    if ref:
        out.append("The reference protocol itself, re-done in scipy (`idim_reference.py`; linear least squares "
                   "on the benchmark's regressors), and with qcar's two remaining differences:\n")
        out.append("| law | decimation filter | sign(qd) | DATA_EMPS % | DATA_EMPS_PULSES % | M [kg] |")
        out.append("|---|---|---|---|---|---|")
        for row in ref:
            out.append(f"| {row['law']} | {row['decimation_filter']} | {row['sign']} | {row['train_pct']:.4g} | "
                       f"{row['test_pct']:.4g} | {row['mass_kg']:.5g} |")
        out.append("")
    try:
        oracle = json.load(open(f"{a.work}/emps_ls_oracle.json"))
    except OSError:
        oracle = None
    if oracle:
        out.append("**The least-squares optimum, checked independently** (`emps_ls_oracle.py`: numpy `lstsq` on the "
                   "benchmark's asymmetric law M qdd + Fv+ qd+ + Fv− qd− + Fc+ [qd > 0] + Fc− [qd < 0], 5 parameters; "
                   "no qcar code). qcar's own samples are its `--residual-out` (qd, force) with qdd recovered from a "
                   "run whose law is c0 + M qdd; the scipy re-do of qcar's pipeline reproduces them to the stated "
                   "median deviation (relative to the peak; the filters' edge padding differs).\n")
        out.append("| samples | sign(qd) columns | DATA_EMPS % | DATA_EMPS_PULSES % | M [kg] | deviation from qcar's samples |")
        out.append("|---|---|---|---|---|---|")
        for row in oracle:
            dev = "–" if row["deviation"] is None else f"{row['deviation']:.2g}"
            out.append(f"| {row['samples']} | {row['sign']} | {row['train_pct']:.4g} | {row['test_pct']:.4g} | "
                       f"{row['mass_kg']:.5g} | {dev} |")
        out.append("")
        ls = oracle[-1]
        out.append(f"Why qcar's benchmark law first missed the optimum ({rel(asym_tanh):.4g} % / {test(asym_tanh):.4g} % "
                   f"against {ls['train_pct']:.4g} "
                   f"% / {ls['test_pct']:.4g} %). Not the law, the bounds, the refit or the differentiator: with "
                   f"`coulomb_friction` for the Coulomb term qcar reaches "
                   f"{rel(asym_tanh):.4g} % / {test(asym_tanh):.4g} %, the least-squares optimum on its own samples "
                   f"({oracle[0]['train_pct']:.4g} % / {oracle[0]['test_pct']:.4g} %, first row). The difference is "
                   "the sign column: IDIM computes sign(qd) at 1 kHz and filters and decimates it in parallel with "
                   "the force, which gives a smooth step at each reversal whose width follows the acceleration; "
                   "`coulomb_friction` evaluates tanh(qd / v_s) on the decimated velocity, and no v_s makes that "
                   "step (v_s goes to its lower bound). qcar's records now carry the parallel-decimated sign "
                   "(`Sample::motion_sign`) and the effect `coulomb_sign` (Fc sign(v), with c0 the two levels "
                   f"Fc+ = c0 + Fc, Fc− = Fc − c0) uses it: {rel(asym):.4g} % / {test(asym):.4g} % with "
                   f"{asym['final']['parameters']} parameters, at the optimum of the last row.\n")
    lin_test, asym_test = test(lin), test(asym)
    verdict = (f"lowers the test figure from {asym_test:.4g} % to {lin_test:.4g} %" if lin_test < asym_test else
               f"does not lower the test figure ({asym_test:.4g} % with the benchmark's law, {lin_test:.4g} % free): "
               "the terms it adds fit the training record's structure but not the pulses'")
    out.append("Reading. The relative error is the same definition (100 ‖e‖/‖y‖) throughout; what changed "
               "is which samples it is computed on and how the rates are taken. Filtering at 40 Hz and "
               "decimating (second row of the protocol table) is what brings the test record from about 8 % to "
               "near the published figure: at 1 kHz the error is dominated by content above 40 Hz (differentiated "
               "encoder noise), which the benchmark's figure never sees. Dropping the edge samples (third row) "
               "removes the filters' and differences' start-up transients, which weigh on the training figure. "
               "The scipy re-do of the reference script shows what remains: its own Chebyshev decimation and "
               "one-sided trimming give the figures of its first rows (the PDF prints 3.1117 %; the script's exact "
               "edge and decimation-phase details are not reproduced), and evaluating sign(qd) after decimation "
               "instead of decimating it costs the 0.1–0.2 points that `coulomb_sign` now recovers. The loop free "
               f"to choose (degree 1) reaches {rel(lin):.4g} % on the training record with "
               f"{lin['final']['parameters']} parameters and {verdict}." + at_bounds(lin) + "\n")
    for title, r in (("The loop, polynomial limited to degree 1 (the benchmark's viscous term)", lin),
                     ("The loop, polynomial degree chosen freely (BIC, 1..10)", free)):
        out.append(f"### {title}\n")
        out.append(HEAD)
        out.append(score_row("baseline polynomial", r, "baseline"))
        out.append(score_row("final", r, "final"))
        v = r["test"]
        out.append(f"\nTest record DATA_EMPS_PULSES (fitted law applied unchanged, same protocol): relative error "
                   f"{v['baseline']['relative_error_pct']:.4g} % (baseline) → {v['relative_error_pct']:.4g} % "
                   f"(final); published 5.9824 % (symmetric IDIM).\n")
        out.append(effects_table(r) + "\n")
        out.append(f"Residual: {r['residual']['statement']}.\n")
    out.append("![EMPS residuals, degree 1](emps_linear.png)\n")
    out.append("![EMPS residuals, free degree](emps_free.png)\n")
    open(a.out, "w").write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
