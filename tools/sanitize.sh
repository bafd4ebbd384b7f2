#!/usr/bin/env bash
# Builds qcar and its whole test suite with AddressSanitizer and
# UndefinedBehaviorSanitizer (GCC: -fsanitize=address,undefined
# -fno-sanitize-recover=undefined, so any undefined behaviour fails its test)
# in a build directory of its own, and runs the default suite there
# (ctest -LE long), the corpus replays of tests/fuzz included. Asserts stay on
# (-O2 without NDEBUG). Non-interactive and idempotent: a second run rebuilds
# only what changed.
#
#   bash tools/sanitize.sh             build everything, run the default suite
#   bash tools/sanitize.sh model sim   only the tests under tests/model and tests/sim
#
# $QCAR_SANITIZE_BUILD is the build directory (default build-sanitize),
# $QCAR_SANITIZE_JOBS the parallel build jobs and tests (default: all cores).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${QCAR_SANITIZE_BUILD:-$root/build-sanitize}"
jobs="${QCAR_SANITIZE_JOBS:-$(nproc)}"
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"

launcher=()
# The area builds below use make in subdirectories of the build tree.
[[ -f "$build/CMakeCache.txt" ]] || launcher+=(-G "Unix Makefiles")
command -v ccache >/dev/null && launcher+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1" -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
  "${launcher[@]}"

# A leak, a bad access or undefined behaviour fails the process that has it.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

# The tests that load the Python module into the (uninstrumented) python3
# interpreter need the sanitizer runtimes preloaded, and leak detection off:
# the interpreter keeps its objects at exit by design, which is not ours.
in_python='^(python\.|figures\.PythonTourFigures$)'

if (($# == 0)); then
  cmake --build "$build" -j"$jobs"
  ctest --test-dir "$build" --output-on-failure -LE long -E "$in_python" -j"$jobs"
  LD_PRELOAD="$(gcc -print-file-name=libasan.so) $(gcc -print-file-name=libubsan.so)" \
    ASAN_OPTIONS="detect_leaks=0" ctest --test-dir "$build" --output-on-failure -LE long -R "$in_python" -j"$jobs"
else
  # The qcar binary (CLI tests run it), then each area's tests.
  cmake --build "$build" -j"$jobs" --target qcar
  for area in "$@"; do
    make -C "$build/tests/$area" -j"$jobs" --no-print-directory
  done
  for area in "$@"; do
    ctest --test-dir "$build/tests/$area" --output-on-failure -LE long -j"$jobs"
  done
fi
