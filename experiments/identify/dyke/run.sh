#!/bin/sh
# The Dyke/NEES MR damper target of issue 12: regenerates
# experiments/identify/dyke/report.md from the record copied under
# experiments/identify/data/mr_damper_dyke_nees/ (gzip -9; decompressed into
# the build directory). One command, from the repository top:
#
#   sh experiments/identify/dyke/run.sh [BUILD_DIR]     (default: build)
#
# Also writes the reported model to BUILD_DIR/identify-work/dyke/lag20.model.json
# (version 7, the voltage lag in schedule.lag) and runs qcar sim on it with
# the damper's sense declared (--sense damper=extension: the record names none).
# Needs a built qcar in BUILD_DIR and Debian's python3. Takes about 24 CPU
# minutes (five identifications of 74,068 samples; 2026-12-25, 2 cores: 14 min wall).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-build}
work="$build/identify-work/dyke"
mkdir -p "$work"
python=/usr/bin/python3
[ -x "$python" ] || python=python3
gzip -dc "$here/../data/mr_damper_dyke_nees/ranran_50_converted.csv.gz" > "$work/ranran_50_converted.csv"
"$python" "$here/study.py" --qcar "$build/qcar" --work "$work" --out "$here/report.md"
echo "wrote $here/report.md"
