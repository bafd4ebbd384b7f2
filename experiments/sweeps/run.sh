#!/usr/bin/env bash
# Regenerates the example sweeps and their figures in this folder:
#   bash experiments/sweeps/run.sh [BUILD_DIR]      (default BUILD_DIR: build)
# Needs a built qcar (cmake --build BUILD_DIR --target qcar) and
# python3-matplotlib. About 10 s on 2 cores.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="${1:-$root/build}"
qcar="$build/qcar"
python=python3
if [ -x /usr/bin/python3 ]; then python=/usr/bin/python3; fi  # Debian's, with matplotlib

"$qcar" sweep "$here/pareto.json" --out "$here/pareto.csv"
"$python" "$root/tools/plot_sweep.py" pareto "$here/pareto.csv" --out "$here/pareto.png" \
  --x sprung_acceleration_wk_rms --y dynamic_tire_load_rms_ratio --group road.class \
  --title "Comfort vs road holding, light corner, paper's nonlinear laws, 20 m/s"

"$qcar" sweep "$here/bump_speed.json" --out "$here/bump_speed.csv"
"$python" "$root/tools/plot_sweep.py" lines "$here/bump_speed.csv" --out "$here/bump_speed.png" \
  --x road.speed --group damper.rate_scale \
  --y sprung_acceleration_peak,suspension_travel_peak_to_peak,dynamic_tire_load_rms_ratio,lift_off_time \
  --title "50 mm bump, 0.5 m long: response vs speed"
