#!/bin/sh
# Regenerates the system-identification benchmark report: Silverbox (measured)
# and Bouc-Wen (simulated) by `qcar identify-system`, with the published
# baselines beside qcar's figures. One command, from the repository top:
#
#   sh experiments/benchmarks/run.sh BUILD_DIR OUT_DIR
#
# Writes OUT_DIR/report.md, OUT_DIR/silverbox.json and OUT_DIR/bouc_wen.json
# (qcar.system_report v1), the identified models and the figures (when
# python3-matplotlib is installed). Needs `qcar` and `bouc_wen_data` built in
# BUILD_DIR (cmake --build BUILD_DIR --target qcar bouc_wen_data). Takes a few
# minutes on two cores.
#
# The protocols below were fixed before any test score was computed, and no
# option was changed after seeing one: the official splits of the benchmarks'
# documents (data/*/SOURCE.md), qcar's default loop options, and the input
# hold `cubic` (both excitations are band-limited well below Nyquist).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: run.sh BUILD_DIR OUT_DIR}
out=${2:?usage: run.sh BUILD_DIR OUT_DIR}
qcar="$build/qcar"
generate="$build/experiments/benchmarks/bouc_wen_data"
[ -x "$qcar" ] || { echo "run.sh: $qcar not found (build the qcar target)" >&2; exit 1; }
[ -x "$generate" ] || { echo "run.sh: $generate not found (build the bouc_wen_data target)" >&2; exit 1; }
mkdir -p "$out"
work="$out/work"
mkdir -p "$work"
python=/usr/bin/python3
[ -x "$python" ] || python=python3

# --- Silverbox -------------------------------------------------------------
# Official split: train on train_val [40650, 105712); test on the multisine
# rest [105712, 127400), the arrow [100, 40575) and the arrow without
# extrapolation [100, 32100); 50 initial samples per test (the initial state
# is estimated on them), RMSE over the rest. fs = 1e7 / 2^14 Hz.
silverbox="$here/data/silverbox/SNLS80mV.csv"
"$qcar" identify-system "$silverbox" --structure oscillator --input V1:V --output V2:V --fs 610.3515625 \
  --rows 40650:105712 --test-rows multisine=105712:127400 --test-rows arrow_full=100:40575 \
  --test-rows arrow_no_extrapolation=100:32100 --init-samples 50 --input-hold cubic \
  --report "$out/silverbox.json" --model-out "$out/silverbox_model.json" > "$out/silverbox.txt"
for test in multisine:105712:127400 arrow_full:100:40575 arrow_no_extrapolation:100:32100; do
  name=${test%%:*}
  rows=${test#*:}
  "$qcar" predict "$out/silverbox_model.json" "$silverbox" --input V1:V --output V2:V --fs 610.3515625 \
    --rows "$rows" --init-samples 50 --out "$work/silverbox_$name.csv" --quiet
done

# --- Bouc-Wen ----------------------------------------------------------------
# Training data generated as the benchmark's document and example script
# describe (bouc_wen_data.cc): a random-phase multisine (phase seed 1), the
# published model integrated at 15 kHz by qcar's own simulator (qcar predict,
# RK4), decimated to 750 Hz, 8e-3 mm RMS output noise (noise seed 2). Tests:
# the two official noise-free validation sets, scored on every point as the
# benchmark does (--init-samples 0): the multisine is one period of a
# periodic steady state (periodic initial state), the sine sweep starts from
# rest.
gzip -dc "$here/data/bouc_wen/val_sinesweep.csv.gz" > "$work/val_sinesweep.csv"
expected=878e7c822954333651f3335f84a04698672f3186f033581a011a04f3b4244c86
actual=$(sha256sum "$work/val_sinesweep.csv" | cut -d' ' -f1)
[ "$actual" = "$expected" ] || { echo "run.sh: val_sinesweep.csv: SHA-256 $actual, expected $expected" >&2; exit 2; }
"$generate" input --seed 1 --out "$work/bw_input.csv"
"$qcar" predict "$here/bouc_wen_truth.json" "$work/bw_input.csv" --input 1 --fs 15000 --initial-state rest \
  --out "$work/bw_response.csv" --quiet
"$generate" assemble --input "$work/bw_input.csv" --response "$work/bw_response.csv" --noise-seed 2 \
  --multisine "$here/data/bouc_wen/val_multisine.csv" --sinesweep "$work/val_sinesweep.csv" --out "$work/bouc_wen.csv"
rm -f "$work/bw_input.csv" "$work/bw_response.csv"
"$qcar" identify-system "$work/bouc_wen.csv" --structure oscillator --input u:N --output y:m --fs 750 \
  --rows 0:40960 --test-rows multisine=40960:49152 --test-rows sinesweep=49152:202152 --init-samples 0 \
  --test-initial multisine=periodic --test-initial sinesweep=rest --input-hold cubic \
  --report "$out/bouc_wen.json" --model-out "$out/bouc_wen_model.json" > "$out/bouc_wen.txt"
"$qcar" predict "$out/bouc_wen_model.json" "$work/bouc_wen.csv" --input u:N --output y:m --fs 750 \
  --rows 40960:49152 --initial-state periodic --init-samples 0 --out "$work/bouc_wen_multisine.csv" --quiet
# A check of the simulator, not of the fit (nothing is chosen from it): the
# published model itself, run by qcar on the validation inputs at 750 Hz with
# 20 RK4 substeps (15 kHz) and the cubic input hold, against the official
# outputs.
for test in multisine:40960:49152:periodic sinesweep:49152:202152:rest; do
  name=${test%%:*}
  rest=${test#*:}
  rows=${rest%:*}
  initial=${rest##*:}
  "$qcar" predict "$here/bouc_wen_truth.json" "$work/bouc_wen.csv" --input u:N --output y:m --fs 750 \
    --rows "$rows" --initial-state "$initial" --init-samples 0 --input-hold cubic \
    --report "$work/truth_$name.json" --quiet
done

"$python" "$here/make_report.py" --out "$out" --work "$work" --truth "$here/bouc_wen_truth.json"
echo "wrote $out/report.md"
