#!/usr/bin/env bash
# Builds and runs qcar's libFuzzer harnesses (tests/fuzz/) in a clang build
# directory of its own ($QCAR_FUZZ_BUILD, default build-fuzz), apart from the
# main GCC build. Needs Debian's clang and libclang-rt-dev (which bring
# libclang_rt.fuzzer): `bash tools/bootstrap.sh --fuzz` installs them.
#
#   tools/fuzz.sh build                configure and build the harnesses
#   tools/fuzz.sh run TARGET [SECONDS] fuzz one target (default 60 s, one process)
#   tools/fuzz.sh all [SECONDS]        fuzz every target in turn, one at a time
#   tools/fuzz.sh merge TARGET         minimize the saved corpus with what runs found
#   tools/fuzz.sh test                 the fuzz tests there: timed runs, then replays
#   tools/fuzz.sh targets              list the targets
#
# A run starts from the saved corpus (tests/fuzz/corpus/TARGET, never
# written) and keeps new inputs in $QCAR_FUZZ_BUILD/fuzz/TARGET/corpus;
# a finding (crash, sanitizer report, leak, timeout, an allocation above
# the limits) is saved there as crash-*, leak-*, timeout-* or oom-* and
# the run exits non-zero. Files named regress-* in the saved corpus are
# reproducers of fixed findings: merge keeps them whatever their coverage.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${QCAR_FUZZ_BUILD:-$root/build-fuzz}"
corpus="$root/tests/fuzz/corpus"

# What is a finding besides crashes and sanitizer reports: more than 2 GiB
# resident, one allocation above 1 GiB, 30 s on one input.
limits=(-rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=30)

targets() {
  for f in "$root"/tests/fuzz/fuzz_*.cc; do
    f="${f##*/fuzz_}"
    echo "${f%.cc}"
  done
}

binary() {
  local bin="$build/tests/fuzz/fuzz_$1"
  if [[ ! -x "$bin" ]]; then
    echo "fuzz.sh: $bin is not built (tools/fuzz.sh build)" >&2
    exit 1
  fi
  echo "$bin"
}

case "${1:-}" in
  build)
    command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (bash tools/bootstrap.sh --fuzz)" >&2; exit 1; }
    launcher=()
    command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
    cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ -DQCAR_FUZZ=ON "${launcher[@]}"
    grep -q '^QCAR_HAVE_LIBFUZZER:INTERNAL=1' "$build/CMakeCache.txt" ||
      { echo "fuzz.sh: clang cannot link libFuzzer here (bash tools/bootstrap.sh --fuzz)" >&2; exit 1; }
    names=()
    for t in $(targets); do names+=(--target "fuzz_$t" --target "fuzz_replay_$t"); done
    cmake --build "$build" -j"${QCAR_FUZZ_JOBS:-2}" "${names[@]}"
    ;;
  run)
    target="${2:?usage: tools/fuzz.sh run TARGET [SECONDS]}"
    seconds="${3:-60}"
    bin="$(binary "$target")"
    work="$build/fuzz/$target"
    mkdir -p "$work/corpus"
    "$bin" "${limits[@]}" -max_total_time="$seconds" -print_final_stats=1 \
      -artifact_prefix="$work/" "$work/corpus" "$corpus/$target"
    ;;
  all)
    for t in $(targets); do "$0" run "$t" "${2:-60}"; done
    ;;
  merge)
    target="${2:?usage: tools/fuzz.sh merge TARGET}"
    bin="$(binary "$target")"
    fresh="$(mktemp -d)" seeds="$(mktemp -d)"
    trap 'rm -rf "$fresh" "$seeds"' EXIT
    find "$corpus/$target" -maxdepth 1 -type f ! -name 'regress-*' -exec cp {} "$seeds/" \;
    mkdir -p "$build/fuzz/$target/corpus"
    "$bin" "${limits[@]}" -merge=1 "$fresh" "$seeds" "$build/fuzz/$target/corpus"
    find "$corpus/$target" -maxdepth 1 -type f ! -name 'regress-*' -delete
    cp "$fresh"/* "$corpus/$target/"
    echo "fuzz.sh: $corpus/$target: $(ls "$corpus/$target" | wc -l) files, $(du -sh "$corpus/$target" | cut -f1)"
    ;;
  test)
    ctest --test-dir "$build" --output-on-failure -L fuzz -R '^fuzz_'
    ;;
  targets)
    targets
    ;;
  *)
    sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'
    exit 1
    ;;
esac
