#!/usr/bin/env python3
"""The Dyke/NEES MR damper target of issue 12 (experiments/identify/dyke/run.sh).

Runs `qcar identify` on ranran_50_converted.csv as the file is, with the
target's options, and writes report.md: fit / select / test RMSE and R^2,
parameter count and model of each run, beside the dual-attention LSTM
reference printed upstream (SOURCE.md). CPU seconds are those of the qcar
child process (resource.getrusage). Standard library only.
"""
import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time

# The target command (issue 12, "What to build" 6), with --t-unit s: the
# header gives no unit and qcar never guesses one.
TARGET = ["--x", "V", "--x-unit", "cm/s", "--y", "F", "--y-unit", "N", "--t", "t", "--t-unit", "s",
          "--aux", "displacement=D:cm", "--aux", "voltage=Y:V", "--split", "0.70,0.15,0.15"]

# The protocol, fixed before any test score of the voltage lag was seen:
# every choice inside a run is the loop's (model-row BIC and the select rows);
# between runs, the reported model is the run named in CHOSEN, the loop with
# the voltage lag and the target's budget of 20 parameters, as it leaves it
# (the test rows choose nothing).
RUNS = [
    ("before", "the loop without the voltage lag (`--no-schedule-lag`: qcar before this study)",
     ["--no-schedule-lag"]),
    ("lag", "the loop with the voltage lag proposed (the default), no parameter budget", []),
    ("lag20", "the loop with the voltage lag and the target's budget (`--max-parameters 20`)",
     ["--max-parameters", "20"]),
    # Added after the protocol above was fixed and lag20's scores were seen: a
    # comparison, never the reported model. With --component damper the
    # damper's sign and range rules (fit/plausibility.h) judge every candidate.
    ("damper20", "the `lag20` run as a damper (`--component damper`: the damper's plausibility rules apply; "
     "a comparison added after the protocol was fixed)", ["--max-parameters", "20", "--component", "damper"]),
    # Added later still (issue 15, a speed comparison, never the reported
    # model): the `lag20` run with every move screened on windows of 20 000
    # model rows first (--screen-samples, README "Screening on windows").
    ("lag20screen", "the `lag20` run screened on windows (`--screen-samples 20000`: each candidate and each "
     "elimination judged first on windows of 20 000 model rows, in full only where it passes there or, a "
     "candidate, predicts the windows' held-out rows worse than the current law; a speed comparison added "
     "after the protocol was fixed)", ["--max-parameters", "20", "--screen-samples", "20000"]),
]
CHOSEN = "lag20"

LSTM = {"rmse": 49.46, "r2": 0.9496}  # SOURCE.md: dual-attention LSTM, 70/15/15 time-ordered, test


def run(qcar, data, work, name, extra, reuse):
    report = os.path.join(work, name + ".json")
    text = os.path.join(work, name + ".txt")
    timing = os.path.join(work, name + ".time.json")
    cmd = [qcar, "identify", data] + TARGET + extra + ["--report", report, "--force"]
    if name == CHOSEN:  # the reported model as a model file (version 7: the voltage lag in schedule.lag)
        cmd += ["--model-out", os.path.join(work, name + ".model.json")]
    if reuse and os.path.exists(report) and os.path.exists(timing):
        with open(report) as f, open(timing) as g:
            r = json.load(f)
            r.update(json.load(g))
        # When the run was made (older timing files lack it: their time of writing), so that a
        # report reusing runs of an earlier qcar says which.
        r.setdefault("_utc", time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(os.path.getmtime(timing))))
        return r
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.time()
    with open(text, "w") as out:
        subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    with open(report) as f:
        r = json.load(f)
    r["_cpu_s"], r["_wall_s"] = cpu, time.time() - start
    r["_utc"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    r["_command"] = " ".join(["qcar", "identify", os.path.basename(data)] + TARGET + extra +
                             (["--model-out", name + ".model.json"] if name == CHOSEN else []))
    with open(timing, "w") as g:
        json.dump({k: r[k] for k in ("_cpu_s", "_wall_s", "_command", "_utc")}, g)
    return r


# The record does not say in which sense its velocity is positive, and a
# damper law must have one (qcar sim refuses to guess): the study declares
# extension positive (--sense damper=extension), an assumption. Why that one:
# the law's force at rest is c0 = -102 N in the record's own sign; counted
# extension positive that is a push of 102 N between the ends (as a damper's
# gas charge pushes), compression positive a pull. The other sense is run
# too, to show how much the choice matters.
SENSE = "extension"
ROAD_AMPLITUDE = 0.01  # m: the sine road of the qcar sim runs, 20 mm peak to peak
SIM_DT = "5e-5"  # s: the law's force lag is 0.16-0.39 ms; qcar sim's default 1 ms step is unstable for it


def voltage_schedule(data, work):
    """The record's first 2 s of voltage, as a --schedule time file."""
    volts = os.path.join(work, "voltage_2s.csv")
    with open(data) as f, open(volts, "w") as out:
        header = [h.strip('"') for h in f.readline().strip().split(",")]
        t, y = header.index("t"), header.index("Y")
        out.write("t [s],voltage [V]\n")
        for line in f:
            row = line.strip().split(",")
            if float(row[t]) > 2.0:
                break
            out.write(f"{row[t]},{row[y]}\n")
    return volts


def try_sim(qcar, volts, work, model_file, options):
    """`qcar sim` on the model file with `options` (a list): (command as shown, exit code, last line of its
    output, its --json document or None, CPU seconds)."""
    tail = ["--road", f"sine:amplitude={ROAD_AMPLITUDE},frequency=1.5", "--t-end", "2"] + options
    metrics = os.path.join(work, "sim.json")
    if os.path.exists(metrics):
        os.remove(metrics)
    cmd = [qcar, "sim", "--vehicle", "light", "--damper", model_file, "--schedule", f"voltage={volts}:voltage"] + tail
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(cmd + ["--json", metrics], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    lines = [l for l in done.stdout.splitlines() if l.strip()]
    shown = " ".join(["qcar", "sim", "--vehicle", "light", "--damper", os.path.basename(model_file), "--schedule",
                      "voltage=voltage_2s.csv:voltage"] + tail)
    document = None
    if done.returncode == 0:
        with open(metrics) as f:
            document = json.load(f)
    return shown, done.returncode, (lines[-1] if lines else "").replace(work + os.sep, ""), document, cpu


def describe(r):
    """The final law as the loop's Pareto list names it, from the report's fields."""
    text = f"degree {r['final']['degree']}" + ("(scheduled)" if r.get("polynomial_schedule") else "")
    for e in r["effects_added"]:
        text += f" + {e['type']}" + ("(scheduled)" if e.get("schedule") else "")
    return text + (" + lagged schedule" if r.get("schedule_lag") else "")


def fmt(x, spec=".2f"):
    return format(x, spec) if isinstance(x, (int, float)) else "-"


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--qcar", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--reuse", action="store_true", help="keep the runs already in --work (report only)")
    a = ap.parse_args()
    data = os.path.join(a.work, "ranran_50_converted.csv")
    results = {name: (desc, run(a.qcar, data, a.work, name, extra, a.reuse)) for name, desc, extra in RUNS}
    load = os.getloadavg()
    chosen = results[CHOSEN][1]

    L = []
    L.append("# Dyke/NEES MR damper: `qcar identify` with the voltage as a scheduling input\n")
    L.append("Regenerated by `sh experiments/identify/dyke/run.sh [BUILD_DIR]` (this file is its output; "
             "do not edit). Record: `ranran_50_converted.csv` (S. Dyke, NEES-2012-1158, doi:10.4231/D3V11VM6X; "
             "`experiments/identify/data/mr_damper_dyke_nees/SOURCE.md`), read as the file is (quoted header, "
             "trailing empty field): 74,068 rows at 3004.8 Hz, random displacement and a random voltage that "
             "switches between about 0 and 2.26 V.\n")
    L.append("## Protocol\n")
    L.append("- Time-ordered split `--split 0.70,0.15,0.15`: the first 70 % of the samples fit, the next 15 % "
             "select, the last 15 % (rows 62,958-74,067, 11,110 samples) test. Laws are fitted on the fit and "
             "select rows; every choice (degree, each effect, the voltage lag) is made by the model-row BIC and "
             "the select RMSE; the test rows are scored once, at the end, and choose nothing.")
    L.append("- The protocol was fixed before any test score of the voltage lag was seen: the reported model is "
             f"the `{CHOSEN}` run's final model as the loop leaves it (voltage lag proposed, at most 20 "
             "parameters, `--max-parameters 20`). The `before` run is the loop without the lag (qcar before "
             "this study) and `lag` the loop without a budget, for comparison.")
    L.append("- `fit`: the final law on the fit and select rows (its refit); `select`: every fold's held-out "
             "rows, each predicted by the law fitted without it (optimistic: they chose the model); `test`: the "
             "test rows. RMSE in N; R^2 = 1 - SSE/SST on the same rows.")
    L.append("- Note the regimes: in the fit and select rows the voltage is high about half of the time and "
             "the velocity's standard deviation is 14 cm/s; in the test rows the voltage is high 3.6 % of the "
             "time and the velocity's standard deviation is 3.5 cm/s. The select score therefore says little "
             "about the test score.\n")
    L.append("## Results\n")
    L.append("| run | model | parameters | fit RMSE [N] | fit R^2 | select RMSE [N] | select R^2 | "
             "test RMSE [N] | test R^2 | CPU [s] |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for name, (desc, r) in results.items():
        L.append(f"| `{name}`{' (reported)' if name == CHOSEN else ''} | {describe(r)} | {r['final']['parameters']} | "
                 f"{fmt(r['fit']['rmse'])} | {fmt(r['fit']['r2'], '.4f')} | {fmt(r['select']['rmse'])} | "
                 f"{fmt(r['select']['r2'], '.4f')} | {fmt(r['test']['rmse'])} | {fmt(r['test']['r2'], '.4f')} | "
                 f"{r['_cpu_s']:.0f} |")
    L.append(f"| baseline of `{CHOSEN}` | polynomial, degree {chosen['baseline']['degree']} | "
             f"{chosen['baseline']['parameters']} | {fmt(chosen['fit']['baseline']['rmse'])} | "
             f"{fmt(chosen['fit']['baseline']['r2'], '.4f')} | {fmt(chosen['select']['baseline']['rmse'])} | "
             f"{fmt(chosen['select']['baseline']['r2'], '.4f')} | {fmt(chosen['test']['baseline']['rmse'])} | "
             f"{fmt(chosen['test']['baseline']['r2'], '.4f')} | |")
    L.append(f"| dual-attention LSTM (upstream, printed) | D, A, Y, V -> F | not stated | - | - | - | - | "
             f"{LSTM['rmse']:.2f} | {LSTM['r2']:.4f} | |")
    L.append("")
    test = chosen["test"]
    sd = test["rmse"] / (1 - test["r2"]) ** 0.5
    sd_lstm = LSTM["rmse"] / (1 - LSTM["r2"]) ** 0.5
    L.append(f"The LSTM's figures are those printed upstream (SOURCE.md); it was not rerun. Its test set is the "
             f"last 15 % of the same time-ordered record, so the rows are the same up to its sequence window; "
             f"RMSE and R^2 imply a test standard deviation of {sd_lstm:.1f} N for its rows and {sd:.1f} N for "
             f"qcar's, consistent with nearly the same samples.\n")
    target_met = test["rmse"] <= 49.5 and chosen["final"]["parameters"] <= 20
    L.append(f"**Target** (test RMSE <= 49.5 N with at most 20 parameters): "
             f"{'met' if target_met else 'not met'}: {test['rmse']:.2f} N with {chosen['final']['parameters']} "
             f"parameters.\n")
    L.append("## Commands\n")
    for name, (desc, r) in results.items():
        L.append(f"- `{name}`: {desc}, {r['_cpu_s']:.0f} CPU s, {r['_wall_s']:.0f} s wall, run {r['_utc']}:  \n"
                 f"  `{r['_command']}`")
    L.append(f"\nMachine: {platform.machine()} ({os.cpu_count()} vCPUs; AMD EPYC Zen 5, shared), load average when this report was written "
             f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}.\n")
    L.append(f"## The reported model (`{CHOSEN}`)\n")
    lag = chosen.get("schedule_lag")
    if lag:
        tc = lag["time_constant"]
        L.append(f"Voltage lag taken at step {lag['step']}: tau = {tc['value'] * 1e3:.3g} ms "
                 f"(95 %: [{tc['ci95'][0] * 1e3:.3g}, {tc['ci95'][1] * 1e3:.3g}] ms), eta = 1/tau = "
                 f"{1 / tc['value']:.3g} 1/s.\n")
    L.append("| parameter | value | unit | 95 % interval | flags |")
    L.append("|---|---|---|---|---|")
    for p in chosen["parameters"]:
        ci = p.get("ci95") or [None, None]
        L.append(f"| `{p['name']}` | {p['value']:.6g} | {p['unit']} | [{fmt(ci[0], '.4g')}, {fmt(ci[1], '.4g')}] | "
                 f"{', '.join(p.get('flags', []))} |")
    types = {e["type"] for e in chosen["effects_added"]}
    hysteretic = "Bouc-Wen" if "bouc_wen" in types else "Dahl" if "hysteresis" in types else "effect"
    L.append("\nThe record is identified as a `generic` component (the target command gives no `--component`), "
             "so no sign or range rules (fit/plausibility.h) apply: the friction force at the low end of the "
             "voltage's range is negative, which `--component damper` would refuse; the voltage is below 0 V "
             f"in few samples, and the {hysteretic} and polynomial terms share the low-voltage force with it.")
    damper = results.get("damper20")
    if damper:
        d = damper[1]
        refused = sorted({r["type"] for r in d.get("refused", [])})
        L.append(f"\nThe `damper20` run (the same options with `--component damper`) applies the damper's rules: "
                 f"{describe(d)}, {d['final']['parameters']} parameters, test RMSE {fmt(d['test']['rmse'])} N "
                 f"(`lag20`: {fmt(chosen['test']['rmse'])} N); candidates refused as implausible: "
                 f"{', '.join(f'`{t}`' for t in refused) if refused else 'none'}. It was added after the "
                 f"protocol was fixed and is a comparison only: the reported model stays `{CHOSEN}`.")
    model_file = os.path.join(a.work, CHOSEN + ".model.json")
    if os.path.exists(model_file):
        with open(model_file) as f:
            m = json.load(f)
        lag_field = m["schedule"].get("lag")
        L.append(f"\n## The model file and `qcar sim`\n")
        L.append(f"`--model-out {CHOSEN}.model.json` writes the law as a version-{m['version']} component model "
                 f"(`qcar.component_model`): the effects {', '.join(e['type'] for e in m['effects'])}, the voltage "
                 f"schedule over [{m['schedule']['domain'][0]:.5g}, {m['schedule']['domain'][1]:.5g}] V"
                 + (f" and its lag, `schedule.lag`: tau = {lag_field['time_constant'] * 1e3:.4g} ms "
                    f"([{lag_field['ci95'][0] * 1e3:.4g}, {lag_field['ci95'][1] * 1e3:.4g}] ms)" if lag_field else "")
                 + ".")
        volts = voltage_schedule(data, a.work)
        shown, code, last, _, _ = try_sim(a.qcar, volts, a.work, model_file, [])
        L.append(f"\nWithout a declared sense, `{shown}` (the record's first 2 s of voltage as the schedule) exits "
                 f"{code}" + (": it runs." if code == 0 else f": `{last}`"))
        shown, code, last, sim, cpu = try_sim(a.qcar, volts, a.work, model_file,
                                              ["--sense", f"damper={SENSE}", "--dt", SIM_DT])
        with open(volts) as f:
            f.readline()
            s0 = float(f.readline().split(",")[1])
        c0 = m["coefficients_si"][0] + (m["coefficient_schedule"]["slopes_si"][0] if m.get("coefficient_schedule") else 0) * s0
        has_lag = any(e["type"] == "lag" for e in m["effects"])
        has_drift = any(e["type"] == "drift" for e in m["effects"])
        L.append(f"\nWith the sense declared (an assumption: the record does not say it; extension positive makes the "
                 f"law's force at rest, {c0:.0f} N in the record's sign at the schedule's first {s0:.3g} V, a push "
                 f"between the ends, as a damper's gas charge pushes) and a step of {SIM_DT} s"
                 + (" (below the force lag's time constant)" if has_lag else "") + ":\n")
        L.append(f"`{shown}`\n")
        if code != 0:
            L.append(f"exits {code}: `{last}`")
        else:
            d = sim["components"]["damper"]
            rd = next(e for e in m["effects"] if e["type"] == "rate_dependence")["parameters"]["coefficient"]
            b = rd * d["force_scale"] / d["input_scale"]
            mt = sim["metrics"]
            L.append(f"runs (exit 0, {cpu:.2f} CPU s, {sim['steps']} RK4 steps). The JSON records the declared sense "
                     f"(`components.damper.rig_sense` = \"{d['rig_sense']}\", `rig_sense_from` = "
                     f"\"{d['rig_sense_from']}\"). The light car's damper scaling (similarity to 1200 N*s/m at rest, "
                     f"from the law's polynomial part at the middle of its schedule's domain) multiplies the law's forces by {d['force_scale']:.4g}, so the "
                     f"rate_dependence term, {rd:.4g} kg on the rig, is an inertance b = {b:.4g} kg between body "
                     f"and wheel; "
                     + ("the law's lag follows it, so its state is the damper's force and the relative "
                        "acceleration is explicit at every RK stage" if has_lag else
                        "only additive effects" + (" and the drift (run as at t = 0, its factor scaling b with "
                                                   "the rest)" if has_drift else "") +
                        " follow it, so b enters the mass matrix, solved at every RK stage")
                     + " (README, **Inertance**). Key outputs:\n")
            L.append("| quantity | value |")
            L.append("|---|---|")
            L.append(f"| static damper force | {sim['static']['damper_force']:.4g} N |")
            L.append(f"| sprung displacement, peak | {mt['sprung_displacement_peak'] * 1e3:.4g} mm |")
            L.append(f"| sprung acceleration, RMS | {mt['sprung_acceleration_rms']:.4g} m/s^2 |")
            L.append(f"| suspension travel, p-p | {mt['suspension_travel_peak_to_peak'] * 1e3:.4g} mm |")
            L.append(f"| dynamic tire load RMS / static | {mt['dynamic_tire_load_rms_ratio']:.4g} |")
            L.append(f"| error estimate, worst relative | {sim['error_estimate']['worst']['relative']:.2g} "
                     f"({sim['error_estimate']['worst']['what']}) |")
            warnings = [w.replace(a.work + os.sep, "") for w in sim["warnings"]]
            L.append(f"\nWarnings: {'; '.join(warnings) or 'none'}.\n")

            def force_at(kind):  # an effect's force parameter (N, rig scale) at the schedule's first value
                e = next(e for e in m["effects"] if e["type"] == kind)
                return e["parameters"]["force"] + (e["schedule"]["slopes"]["force"] if e.get("schedule") else 0) * s0
            forces = " and ".join(f"its {name} force {force_at(kind):.0f} N" for kind, name in
                                  (("coulomb_friction", "friction"), ("hysteresis", "Dahl"))
                                  if any(e["type"] == kind for e in m["effects"]))
            travel = mt['suspension_travel_peak_to_peak']
            road = 2 * ROAD_AMPLITUDE
            how = ("holds the suspension nearly rigid" if travel < 0.25 * road else
                   "lets the suspension move less than the road does" if travel < road else
                   "lets the suspension move more than the road does")
            L.append(f"The suspension travel of {travel * 1e3:.3g} mm p-p on a {road * 1e3:.3g} mm "
                     f"p-p road ({travel / road:.2g} of it) says the scaled MR damper {how} at the record's voltage: "
                     f"at {s0:.3g} V {forces or 'its force terms'} on the rig, times {d['force_scale']:.3g}, and its force at rest "
                     f"({c0:.0f} N times {d['force_scale']:.3g}) carries {sim['static']['damper_force']:.0f} N of the "
                     f"body's weight. The similarity factor is taken from the polynomial's slope alone, which this "
                     f"law's friction terms dwarf; the run shows that the identified model runs, not how this "
                     f"damper would ride in the light car.")
            other = "compression" if SENSE == "extension" else "extension"
            _, code2, last2, sim2, _ = try_sim(a.qcar, volts, a.work, model_file,
                                               ["--sense", f"damper={other}", "--dt", SIM_DT])
            if code2 == 0:
                mt2 = sim2["metrics"]
                L.append(f"\nDeclared {other} positive instead: static damper force {sim2['static']['damper_force']:.4g} N, "
                         f"suspension travel {mt2['suspension_travel_peak_to_peak'] * 1e3:.4g} mm p-p, sprung "
                         f"acceleration RMS {mt2['sprung_acceleration_rms']:.4g} m/s^2: the sense matters through the "
                         f"law's even terms.")
            else:
                L.append(f"\nDeclared {other} positive instead: exit {code2}, `{last2}`.")
    L.append("\nSteps of the loop (select RMSE, N; the added candidate of each step):\n")
    for i, step in enumerate(chosen["steps"], 1):
        added = [t for t in step if t.get("added")]
        if added:
            L.append(f"- step {i}: `{added[0]['type']}`, select RMSE {added[0]['select_rmse']:.2f}")
    with open(a.out + ".tmp", "w") as f:
        f.write("\n".join(L) + "\n")
    os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    sys.exit(main())
