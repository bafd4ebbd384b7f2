#!/bin/sh
# The quarter-car rig example, end to end (README, "Quarter-car rig
# records"): experiments/rig/run.sh BUILD_DIR OUT_DIR
#   1. synthetic component tests of spring, damper and tire;
#   2. qcar fit on each;
#   3. the vehicle file that references the three models;
#   4. a rig record (make_rig_record, the tests' independent generator) of the
#      same corner whose damper has a 8 ms force lag, which the damper's
#      constant-velocity dyno points cannot show, and a second record (another
#      seed) for validation;
#   5. qcar identify-system --structure quarter-car;
#   6. the before/after table per signal (OUT/table.md) and the overlay
#      figure (OUT/rig.png);
#   7. qcar sim with the identified vehicle.
set -eu
BUILD=$(cd "$1" && pwd)
OUT=$2
HERE=$(cd "$(dirname "$0")" && pwd)
QCAR="$BUILD/qcar"
mkdir -p "$OUT"
cd "$OUT"
# Debian's interpreter (the one with python3-numpy), as the plot scripts use.
PYTHON=/usr/bin/python3
[ -x "$PYTHON" ] || PYTHON=python3

"$PYTHON" "$HERE/make_component_tests.py" .
"$QCAR" fit spring.csv --x deflection --y force --component spring --x-convention "compression positive" \
  --y-convention "resisting compression positive" --max-degree 5 --json spring.json --quiet --force
"$QCAR" fit damper.csv --x velocity --y force --component damper --x-convention "compression positive" \
  --y-convention "resisting compression positive" --max-degree 5 --json damper.json --quiet --force
"$QCAR" fit tire.csv --x deflection --y force --component tire --x-convention "compression positive" \
  --y-convention "resisting compression positive" --max-degree 5 --json tire.json --quiet --force
cat > vehicle.json <<JSON
{"schema": "qcar.vehicle", "version": 1, "name": "rig-example", "description": "component models from qcar fit",
 "sources": ["experiments/rig/make_component_tests.py"], "sprung_mass": 300, "unsprung_mass": 40,
 "gravity": 9.80665, "spring": {"law": "spring.json"}, "damper": {"law": "damper.json"}, "tire": {"law": "tire.json"}}
JSON
"$BUILD/experiments/rig/make_rig_record" rig.csv truth_vehicle.json --effect damper_lag --duration 30 --rate 1000 --seed 11
"$BUILD/experiments/rig/make_rig_record" rig_validate.csv truth_vehicle.json --effect damper_lag --duration 15 --rate 1000 --seed 12
"$QCAR" identify-system rig.csv --structure quarter-car --vehicle vehicle.json --t t --road road \
  --measure a_s=a_s --measure a_u=a_u --measure susp_travel=susp_travel --measure tire_force=tire_force \
  --validate rig_validate.csv --report report.json --model-out identified --plot rig.png --force | tee identify.txt
"$PYTHON" - <<'PY'
import json
r = json.load(open("report.json"))
lines = ["| signal | unit | noise | baseline | factors only | final | test tail: baseline | final | validation: baseline | final |",
         "|---|---|---|---|---|---|---|---|---|---|"]
tail = r["tests"][0]
val = r["tests"][1] if len(r["tests"]) > 1 else None
for s in r["signals"]:
    n = s["name"]
    row = [n, s["unit"], "%.4g" % s["noise"], "%.4g" % r["baseline"]["rmse"][n], "%.4g" % r["reference"]["rmse"][n],
           "%.4g" % r["final"]["rmse"][n], "%.4g" % tail["baseline"]["rmse"][n], "%.4g" % tail["rmse"][n]]
    row += ["%.4g" % val["baseline"]["rmse"][n], "%.4g" % val["rmse"][n]] if val else ["-", "-"]
    lines.append("| " + " | ".join(row) + " |")
added = ", ".join("%s %s (%s)" % (e["component"], e["type"], ", ".join("%s %.4g" % kv for kv in e["parameters"].items()))
                  for e in r["effects_added"]) or "none"
lines += ["", "effects added: " + added, "", "RMSE in each signal's column unit; training rows unless marked.",
          "%.1f s wall, %.1f s processor time, %d simulations." % (r["seconds"], r["cpu_seconds"], r["simulations"])]
open("table.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
# qcar sim with the identified vehicle, on the first 5 s of the rig's post motion.
"$PYTHON" -c "
import csv
rows = list(csv.reader(open('rig.csv')))
with open('road_profile.csv', 'w') as f:
    f.write('t [s],road [mm]\\n')
    for r in rows[1:5001]:
        f.write(r[0] + ',' + r[1] + '\\n')
"
"$QCAR" sim --vehicle identified/vehicle.json --road file:road_profile.csv --t-end 4.99 --out sim_identified.csv --force \
  | tee sim_identified.txt
