#!/bin/sh
# Regenerates experiments/identify/report.md and its figures from the data
# copied under experiments/identify/data/. One command, from the repository top:
#
#   sh experiments/identify/run.sh [BUILD_DIR]     (default: build)
#
# Needs a built qcar in BUILD_DIR and Debian's python3 with numpy/scipy/matplotlib.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-build}
qcar="$build/qcar"
work="$build/identify-work"
mkdir -p "$work"
python=/usr/bin/python3
[ -x "$python" ] || python=python3

# EMPS: force [N] = gtau * vir, gtau = 35.15065188 N/V (SOURCE.md); the
# position qm is the input, differentiated by qcar (--x-is-position). qcar
# reads the original .mat files but cannot scale a column, so the force is
# derived here from the .mat variables t, qm and vir (scipy.io.loadmat; t and
# qm at %.17g, i.e. the same doubles, the force at %.12g).
for set in DATA_EMPS DATA_EMPS_PULSES; do
  "$python" -c 'import sys, scipy.io
m = scipy.io.loadmat(sys.argv[1]); t, qm, vir = (m[k].ravel() for k in ("t", "qm", "vir"))
sys.stdout.write("t_s,qm_m,force_N\n" + "".join("%.17g,%.17g,%.12g\n" % (a, b, 35.15065188 * c) for a, b, c in zip(t, qm, vir)))' \
    "$here/data/emps/$set.mat" > "$work/$set.force.csv"
done

# The IDIM protocol of the benchmark's reference script (EMPS.zip, IDIM-LS;
# Janot, Gautier, Brunot 2019), taken as stated, not tuned on either record:
# qm through a 4th-order Butterworth at 100 Hz forward and backward
# (--lowpass-hz 100; qcar applies it to the force too), velocity and
# acceleration by central differences (--central-differences), 50 edge
# samples dropped (--trim-edges 50), decimation by round(0.8 fnyq / 40) = 10
# with an anti-alias low-pass applied in parallel to the force and to the
# signals the law is evaluated on (--decimate 10); errors on those samples.
emps_in="$work/DATA_EMPS.force.csv --x qm_m --x-unit m --x-is-position --y force_N --y-unit N --t t_s --component generic --validate $work/DATA_EMPS_PULSES.force.csv"
idim="--lowpass-hz 100 --lowpass-order 4 --central-differences --trim-edges 50 --decimate 10"
emps="$emps_in $idim"
# 1. The benchmark's law is linear in velocity: the loop must find the rest.
"$qcar" identify $emps --max-degree 1 --report "$work/emps_linear.json" --residual-out "$work/emps_linear.csv" \
  --plot "$here/emps_linear.png" > "$work/emps_linear.txt"
# 2. The same with the polynomial degree chosen freely (1..10, BIC).
"$qcar" identify $emps --report "$work/emps_free.json" --plot "$here/emps_free.png" > "$work/emps_free.txt"
# 3. The benchmark's own laws, for comparison with its figures: symmetric
#    (inertia, Coulomb, viscous, offset) and asymmetric (+ a viscous kink).
#    coulomb_sign is the benchmark's sign(qd) column, decimated in parallel
#    as IDIM does; coulomb_friction's tanh(qd / v_s) of the decimated
#    velocity is kept beside it for comparison.
"$qcar" identify $emps --max-degree 1 --effects rate_dependence,coulomb_sign --quiet --report "$work/emps_sym.json"
"$qcar" identify $emps --max-degree 1 --effects rate_dependence,coulomb_sign,asymmetry --quiet \
  --report "$work/emps_asym.json"
"$qcar" identify $emps --max-degree 1 --effects rate_dependence,coulomb_friction,asymmetry --quiet \
  --report "$work/emps_asym_tanh.json"
# An independent check of the least-squares optimum (numpy lstsq, no qcar
# code): on qcar's own samples (--residual-out of a run whose law is c0 +
# M qdd, from which qdd is recovered), and on a scipy re-do of qcar's
# pipeline with the sign column decimated in parallel.
"$qcar" identify $emps_in $idim --min-degree 0 --max-degree 0 --effects rate_dependence --min-delta-bic 0 \
  --min-improvement 0 --quiet --report "$work/emps_samples.json" --residual-out "$work/emps_samples.csv"
"$qcar" identify "$work/DATA_EMPS_PULSES.force.csv" --x qm_m --x-unit m --x-is-position --y force_N --y-unit N \
  --t t_s --component generic $idim --min-degree 0 --max-degree 0 --effects rate_dependence --min-delta-bic 0 \
  --min-improvement 0 --quiet --report "$work/emps_samples_test.json" --residual-out "$work/emps_samples_test.csv"
# 4. What the gap to the published figures was made of: the earlier protocol
#    (Savitzky-Golay window 21 on position and force, no decimation), then the
#    IDIM filtering without the edge trimming.
"$qcar" identify $emps_in --max-degree 1 --sg-window 21 --smooth-y --quiet --report "$work/emps_sg.json"
"$qcar" identify $emps_in --max-degree 1 --lowpass-hz 100 --central-differences --decimate 10 --quiet \
  --report "$work/emps_notrim.json"
# The reference protocol itself in scipy, and the least-squares oracle.
"$python" "$here/idim_reference.py" --data "$here/data/emps" --out "$work/idim_reference.json"
"$python" "$here/emps_ls_oracle.py" --data "$here/data/emps" --work "$work" --out "$work/emps_ls_oracle.json"

# Labcontrol MR damper, test 4.1 (12.375 mm, 0.8403 Hz), the test the authors'
# Dahl parameters in maincode.m were fitted for.
lab="$here/data/mr_damper_labcontrol/data_simulation_4.1_MRdamper.csv"
"$qcar" identify "$lab" --x velocity_mm_s --x-unit mm/s --y force_N --y-unit N --t t_s \
  --aux displacement_mm --aux-unit mm --component damper --report "$work/labcontrol.json" \
  --residual-out "$work/labcontrol.csv" --plot "$here/labcontrol.png" > "$work/labcontrol.txt"

# Labcontrol cross-test table: at each voltage, identify on one test and
# score on the others (--validate). Every record's force and displacement
# are centred on their means first (the sensor offsets differ between tests;
# the authors' own file for test 4.1 is ensaio1.1 shifted by constants).
# Laws: the free loop, and the Dahl law refitted (degree 1 + hysteresis:
# c0 + Kx v + Kw z). The authors' printed Dahl parameters are scored on the
# same centred records by make_report.py.
labdir="$here/data/mr_damper_labcontrol"
labargs="--x velocity_mm_s --x-unit mm/s --y force_N --y-unit N --t t_s --aux displacement_mm --aux-unit mm --component damper --quiet"
center() {  # gzip or plain CSV -> the same columns, force and displacement minus their means
  "$python" -c 'import sys, numpy as np
d = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1); d[:, 1] -= d[:, 1].mean(); d[:, 3] -= d[:, 3].mean()
np.savetxt(sys.argv[2], d, delimiter=",", fmt="%.10g", header="t_s,displacement_mm,velocity_mm_s,force_N", comments="")' "$1" "$2"
}
center "$lab" "$work/lab_ensaio1.1.csv"
for name in ensaio4.1 ensaio7.1 ensaio1.2.2 ensaio4.2.2 ensaio7.2.2 ensaio.B.1 ensaio.B.5 ensaio.B.9; do
  center "$labdir/$name.csv.gz" "$work/lab_$name.csv"
done
for group in "ensaio1.1 ensaio4.1 ensaio7.1" "ensaio1.2.2 ensaio4.2.2 ensaio7.2.2" "ensaio.B.1 ensaio.B.5 ensaio.B.9"; do
  set -- $group
  train=$1; shift
  for other in "$@"; do
    "$qcar" identify "$work/lab_$train.csv" $labargs --validate "$work/lab_$other.csv" \
      --report "$work/labx_free_${train}_$other.json" > /dev/null
    "$qcar" identify "$work/lab_$train.csv" $labargs --validate "$work/lab_$other.csv" --max-degree 1 \
      --effects hysteresis --report "$work/labx_dahl_${train}_$other.json" > /dev/null
  done
done

sh "$here/dyke/run.sh" "$build"  # Dyke/NEES MR damper: its own report, experiments/identify/dyke/report.md
"$python" "$here/make_report.py" --work "$work" --lab "$lab" --out "$here/report.md"
echo "wrote $here/report.md"
