#!/usr/bin/env python3
"""The benchmark report (experiments/benchmarks/run.sh): markdown tables from the
qcar.system_report files, the published baselines beside them, and figures
(when matplotlib is installed; the tables do not need it).

Baselines are transcribed from the data sets' SOURCE.md files, with their
sources; they are compared on the same test sets and metric (free-run
simulation RMSE), see the notes in the report for where they differ.
"""
import argparse
import csv
import json
import math
import os
import sys

SILVERBOX_TESTS = ["multisine", "arrow_full", "arrow_no_extrapolation"]
# Champneys et al. 2024, MDCHAMP/nonlinear_baselines data_NN (mV).
SILVERBOX_BASELINES = [
    ("GRU", [1.490, 2.802, 0.947]),
    ("LSTM", [1.504, 2.678, 0.960]),
    ("OLSTM", [1.515, 2.385, 1.075]),
    ("RNN", [1.640, 4.875, 1.732]),
    ("FIR-MLP", [18.93, 20.20, 15.34]),
    ("SUBNET / SS-encoder nx=8 (notebook)", [None, 5.79, 2.04]),
    ("FROLS polynomial NARX (SysIdentPy)", [7.73, None, None]),
]
# dynoNet paper (m, multisine, simulation).
BOUC_WEN_BASELINES = [("PNLSS, hysteresis-tailored", 1.87e-5), ("dynoNet", 4.52e-5), ("NFIR", 16.3e-5)]
BOUC_WEN_TRUTH = {"mass": 2.0, "spring_1": 5e4, "damper_1": 10.0, "bouc_wen.alpha": 5e4,
                  "bouc_wen.beta_gamma": 800.0, "bouc_wen.beta_delta": -1100.0, "bouc_wen.nu": 1.0}


def fmt(v, spec=".4g"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def test_of(report, name):
    for t in report["tests"]:
        if t["name"] == name:
            return t
    raise KeyError(name)


def parameter_table(report, truth=None):
    lines = ["| parameter | value | std. error | unit |" + (" published truth |" if truth else ""),
             "|---|---:|---:|---|" + ("---:|" if truth else "")]
    for p in report["parameters"]:
        row = f"| {p['name']} | {fmt(p['value'], '.8g')} | {fmt(p['stderr'], '.3g')} | {p['unit']} |"
        if truth:
            row += f" {fmt(truth.get(p['name']), '.6g')} |"
        lines.append(row)
    return lines


def steps_table(report, scale, unit):
    lines = [f"| step | change | select RMSE [{unit}] | ΔBIC | result |", "|---:|---|---:|---:|---|"]
    for i, step in enumerate(report["steps"], 1):
        for t in step:
            if not t["applicable"]:
                lines.append(f"| {i} | {t['change']} | - | - | not tried: {t['why_not']} |")
            elif t.get("failed"):
                lines.append(f"| {i} | {t['change']} | - | - | failed: {t['message']} |")
            else:
                result = "**added**" if t["added"] else ("qualifies" if t["qualifies"] else "-")
                lines.append(f"| {i} | {t['change']} | {fmt(t['select_rmse'] * scale)} | {fmt(t['delta_bic'], '.1f')} | {result} |")
    return lines


def read_csv(path):
    with open(path) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header, body = rows[0], rows[1:]
    return {h: [float(r[i]) for r in body] for i, h in enumerate(header)}


def figures(out, work):
    try:
        sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tools"))
        from qcar_plot import save_atomically
        import matplotlib.pyplot as plt
        import numpy as np
    except ImportError:
        return []
    made = []
    for name, files, unit, scale in [
            ("silverbox", [("multisine", "silverbox_multisine.csv"), ("arrow_full", "silverbox_arrow_full.csv")],
             "mV", 1e3),
            ("bouc_wen", [("multisine", "bouc_wen_multisine.csv")], "mm", 1e3)]:
        fig, ax = plt.subplots(len(files), 2, figsize=(12, 3.6 * len(files)), squeeze=False)
        for row, (test, file) in enumerate(files):
            path = os.path.join(work, file)
            if not os.path.exists(path):
                continue
            data = read_csv(path)
            keys = list(data.keys())
            t, sim, meas, res = (np.array(data[k]) for k in keys[:4])
            window = slice(50, min(len(t), 650))
            a = ax[row][0]
            a.plot(t[window], meas[window] * scale, color="0.5", lw=1.6, label="measured")
            a.plot(t[window], sim[window] * scale, color="tab:blue", lw=0.8, label="qcar (simulated)")
            a.plot(t[window], res[window] * scale * 10, color="tab:red", lw=0.6, label="residual x 10")
            a.set_xlabel("time in the test set [s]")
            a.set_ylabel(f"output [{unit}]")
            a.set_title(f"{name}: {test}")
            a.legend(fontsize=7)
            a = ax[row][1]
            dt = t[1] - t[0]
            f = np.fft.rfftfreq(len(res), dt)
            a.semilogy(f[1:], np.abs(np.fft.rfft(meas - meas.mean()))[1:] / len(meas) * scale, lw=0.4, color="0.5",
                       label="output")
            a.semilogy(f[1:], np.abs(np.fft.rfft(res - res.mean()))[1:] / len(res) * scale, lw=0.4, color="tab:red",
                       label="residual")
            a.set_xlabel("frequency [Hz]")
            a.set_ylabel(f"amplitude [{unit}]")
            a.legend(fontsize=7)
        fig.tight_layout()
        target = os.path.join(out, f"{name}.png")
        save_atomically(fig, target)
        made.append(f"{name}.png")
    return made


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", required=True)
    parser.add_argument("--work", required=True)
    parser.add_argument("--truth", required=True)
    args = parser.parse_args()
    with open(os.path.join(args.out, "silverbox.json")) as f:
        sb = json.load(f)
    with open(os.path.join(args.out, "bouc_wen.json")) as f:
        bw = json.load(f)
    truth_check = {}
    for name in ["multisine", "sinesweep"]:
        path = os.path.join(args.work, f"truth_{name}.json")
        if os.path.exists(path):
            with open(path) as f:
                truth_check[name] = json.load(f)

    lines = ["# System identification benchmarks: Silverbox and Bouc-Wen", "",
             "Regenerated by `sh experiments/benchmarks/run.sh BUILD_DIR OUT_DIR`. Every qcar figure is a free-run "
             "simulation of the identified model on test rows that no choice of the identification saw "
             "(`qcar.system_report` files `silverbox.json`, `bouc_wen.json` beside this report). The protocols "
             "(splits, initial samples, options) were fixed before any test score was computed.", ""]

    # ---------------------------------------------------------------- Silverbox
    scale = 1e3  # V -> mV
    lines += ["## Silverbox (measured electronic Duffing oscillator)", "",
              "Training on `train_val` [40650, 105712) (65,062 samples), tests as the benchmark defines them, 50 "
              "initial samples each (the initial state is estimated on them, then the model runs free), RMSE over "
              "the rest, in mV.", ""]
    lines += ["| model | parameters | multisine | arrow full | arrow no-extrapolation |", "|---|---:|---:|---:|---:|"]
    final = [test_of(sb, t)["rmse"] * scale for t in SILVERBOX_TESTS]
    ee = [test_of(sb, t)["equation_error"]["rmse"] * scale for t in SILVERBOX_TESTS]
    base = [test_of(sb, t)["baseline"]["rmse"] * scale for t in SILVERBOX_TESTS]
    n_final = len(sb["parameters"])  # fitted (the gain is fixed at 1 and not listed)
    lines.append(f"| **qcar, simulation error** (final structure) | {n_final} | " +
                 " | ".join(f"**{fmt(v, '.3f')}**" for v in final) + " |")
    lines.append(f"| qcar, same structure by equation error | {n_final} | " + " | ".join(fmt(v, ".3f") for v in ee) + " |")
    lines.append(f"| qcar, linear baseline (simulation error) | 4 | " + " | ".join(fmt(v, ".3f") for v in base) + " |")
    for name, values in SILVERBOX_BASELINES:
        lines.append(f"| {name} | thousands | " + " | ".join(fmt(v, ".3f") for v in values) + " |")
    lines += ["", "Target: at most 1.0 mV on each test set. " +
              ("**Met on all three.**" if all(v <= 1.0 for v in final) else
               "**Not met on: " + ", ".join(t for t, v in zip(SILVERBOX_TESTS, final) if v > 1.0) + ".**"), ""]
    lines += ["Final model (SI; the equation `m y'' + F_d(y') + F_s(y) = u + f0` in volts, b = 1):", ""]
    lines += parameter_table(sb)
    lines += ["", "The loop (select block: " + json.dumps(sb["protocol"]["select_rows"]) + "):", ""]
    lines += steps_table(sb, scale, "mV")
    r = sb["residual"]
    lines += ["", f"Residual of the training simulation: RMS {fmt(r['rms'] * scale, '.4f')} mV, Ljung-Box p = "
              f"{fmt(r['whiteness']['p_value'], '.3g')} ({'white' if r['white'] else 'not white'}), periodogram peak "
              f"{fmt(r['dominant_frequency_hz'], '.4g')} Hz with {fmt(100 * r['frequency_power_fraction'], '.1f')} % of "
              f"the power (before, linear model: RMS {fmt(r['before']['rms'] * scale, '.3f')} mV, peak "
              f"{fmt(r['before']['dominant_frequency_hz'], '.4g')} Hz).", ""]
    lines += [f"Time: {fmt(sb['seconds'], '.1f')} s wall, {fmt(sb['cpu_seconds'], '.1f')} s of processor time for the "
              f"whole identification ({sb['simulation']['substeps']} RK4 substeps per sample, "
              f"{sb['simulation']['input_hold']} input hold).", ""]

    # ---------------------------------------------------------------- Bouc-Wen
    lines += ["## Bouc-Wen (simulated hysteretic oscillator)", "",
              "Training data generated by qcar following the benchmark's guidance (`bouc_wen_data.cc`: random-phase "
              "multisine 5-150 Hz at 50 N RMS, the published model integrated at 15 kHz by `qcar predict`, decimated "
              "to 750 Hz, 8e-3 mm RMS noise; phase seed 1, noise seed 2; 40,960 samples). Tests: the two official "
              "noise-free validation sets, scored on every point (the benchmark's figure of merit): the multisine "
              "from its periodic steady state, the sine sweep from rest. RMSE in m.", ""]
    lines += ["| model | multisine | sine sweep |", "|---|---:|---:|"]
    ms, ss = test_of(bw, "multisine"), test_of(bw, "sinesweep")
    lines.append(f"| **qcar, simulation error** | **{fmt(ms['rmse'], '.3e')}** | **{fmt(ss['rmse'], '.3e')}** |")
    lines.append(f"| qcar, same structure by equation error | {fmt(ms['equation_error']['rmse'], '.3e')} | "
                 f"{fmt(ss['equation_error']['rmse'], '.3e')} |")
    lines.append(f"| qcar, linear baseline | {fmt(ms['baseline']['rmse'], '.3e')} | {fmt(ss['baseline']['rmse'], '.3e')} |")
    for name, value in BOUC_WEN_BASELINES:
        lines.append(f"| {name} | {fmt(value, '.3e')} | - |")
    lines += ["", "Target: multisine RMSE at most 1.0e-5 m. " +
              ("**Met.**" if ms["rmse"] <= 1e-5 else "**Not met.**"), ""]
    if truth_check:
        lines += ["Simulator check (the published parameters themselves, not a fit, run by `qcar predict` at 750 Hz "
                  "with 20 substeps and the cubic input hold): RMSE against the official outputs " +
                  ", ".join(f"{k} {fmt(v['rmse'], '.3e')} m" for k, v in truth_check.items()) +
                  ". This is the floor set by qcar's input reconstruction and integration, not by the model.", ""]
    lines += ["Identified parameters beside the published truth (beta_gamma = beta gamma, beta_delta = beta delta):", ""]
    lines += parameter_table(bw, BOUC_WEN_TRUTH)
    lines += ["", "The loop:", ""]
    lines += steps_table(bw, 1.0, "m")
    r = bw["residual"]
    lines += ["", f"Residual of the training simulation: RMS {fmt(r['rms'], '.3e')} m (the added noise is 8.0e-06 m), "
              f"Ljung-Box p = {fmt(r['whiteness']['p_value'], '.3g')} ({'white' if r['white'] else 'not white'}).", ""]

    made = figures(args.out, args.work)
    for name in made:
        lines += [f"![{name}]({name})", ""]
    if not made:
        lines += ["(Figures skipped: python3-matplotlib is not installed.)", ""]
    with open(os.path.join(args.out, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
