#!/usr/bin/env bash
# Mutation check: does the test suite catch the bugs that matter?
#
#   tools/mutation_check.sh BUILD_DIR [NAME...]
#
# Applies, one at a time, the planted bugs listed in tests/mutations.txt
# (all of them in list order, or the ones NAMEd in the order given),
# rebuilds BUILD_DIR incrementally, and
# runs the test the list expects to catch the bug. If that test fails the
# mutation is "caught"; if it passes, the whole default suite (ctest -LE long)
# runs, stopping at the first failure: "caught by another test" or
# "survived". A mutation that does not compile is reported as an error (the
# list is wrong, not the tests). Exit status: 0 when every mutation was
# caught, 1 otherwise, 2 for usage or list errors.
#
# The source tree is mutated in place, one file at a time, and always
# restored: a trap restores it on exit and on signals, and a journal in
# BUILD_DIR/mutation-check (the original file and its path) lets the next
# run restore it after a SIGKILL or a power cut before doing anything else.
# After the last mutation the build directory is rebuilt from the restored
# sources, so it holds no mutated binaries. Do not edit the source tree
# while it runs. Environment: QCAR_MUTATION_JOBS (build jobs, default 2).
set -uo pipefail

usage() { echo "usage: $0 BUILD_DIR [NAME...]" >&2; exit 2; }
[[ $# -ge 1 ]] || usage
build_dir=$(cd "$1" 2>/dev/null && pwd) || { echo "mutation_check: no build directory '$1'" >&2; exit 2; }
shift
source_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
list="$source_dir/tests/mutations.txt"
jobs=${QCAR_MUTATION_JOBS:-2}
journal="$build_dir/mutation-check"
[[ -f "$build_dir/CTestTestfile.cmake" ]] || { echo "mutation_check: $build_dir is not a configured build" >&2; exit 2; }
command -v python3 >/dev/null || { echo "mutation_check: needs python3" >&2; exit 2; }

# ---------------------------------------------------------------- journal
# $journal/active holds the relative path of the mutated file while a
# mutation is applied; $journal/original is that file's unmutated copy.
restore() {
  if [[ -f "$journal/active" ]]; then
    local path
    path=$(<"$journal/active")
    # Copy then rename: the source file is never half-written.
    cp -p "$journal/original" "$source_dir/$path.mutation-restore" &&
      mv -f "$source_dir/$path.mutation-restore" "$source_dir/$path" &&
      touch "$source_dir/$path" &&  # newer than the mutated objects: make rebuilds it
      rm -f "$journal/active" "$journal/original"
  fi
}
mkdir -p "$journal"
if [[ -f "$journal/active" ]]; then
  echo "mutation_check: restoring $(<"$journal/active") left mutated by an interrupted run"
  restore
fi
trap 'restore' EXIT
trap 'restore; exit 130' INT
trap 'restore; exit 143' TERM
trap 'restore; exit 129' HUP

# ---------------------------------------------------------------- the list
# Parsed once by python3 into a file of NUL-separated fields (name, file,
# find, replace, test). Each `find` must occur exactly once in its file.
records="$journal/records"
python3 - "$list" "$source_dir" "$@" >"$records" <<'EOF'
import sys
path, root, wanted = sys.argv[1], sys.argv[2], set(sys.argv[3:])
blocks, block, errors = [], {}, []
for number, line in enumerate(open(path, encoding="utf-8"), 1):
    line = line.rstrip("\n")
    if line.startswith("#"):
        continue
    if not line.strip():
        if block: blocks.append(block); block = {}
        continue
    key, sep, value = line.partition(": ")
    if not sep or key not in ("name", "file", "find", "replace", "test"):
        errors.append(f"{path}:{number}: expected 'name|file|find|replace|test: VALUE'")
        continue
    block[key] = value
    block.setdefault("line", number)
if block: blocks.append(block)
names = set()
for b in blocks:
    missing = [k for k in ("name", "file", "find", "replace", "test") if k not in b]
    if missing:
        errors.append(f"{path}:{b['line']}: block lacks {', '.join(missing)}"); continue
    if b["name"] in names:
        errors.append(f"{path}:{b['line']}: duplicate name {b['name']}")
    names.add(b["name"])
    try:
        text = open(f"{root}/{b['file']}", encoding="utf-8").read()
    except OSError as e:
        errors.append(f"{path}:{b['line']}: {b['name']}: cannot read {b['file']}: {e.strerror}"); continue
    count = text.count(b["find"])
    if count != 1:
        errors.append(f"{path}:{b['line']}: {b['name']}: 'find' occurs {count} times in {b['file']} (must be once)")
unknown = wanted - names
if unknown:
    errors.append(f"no mutation named {', '.join(sorted(unknown))}")
if errors:
    print("\n".join(errors), file=sys.stderr); sys.exit(2)
order = sys.argv[3:] or [b["name"] for b in blocks]  # NAMEs run in the order given
by_name = {b["name"]: b for b in blocks}
for name in dict.fromkeys(order):
    b = by_name[name]
    sys.stdout.write("\0".join(b[k] for k in ("name", "file", "find", "replace", "test")) + "\0")
EOF
[[ $? -eq 0 ]] || exit 2

mutate() {  # file find replace: literal, exactly once (checked above)
  python3 - "$source_dir/$1" "$2" "$3" <<'EOF'
import os, sys
path, find, replace = sys.argv[1:]
text = open(path, encoding="utf-8").read()
assert text.count(find) == 1
with open(path + ".mutation-tmp", "w", encoding="utf-8") as out:
    out.write(text.replace(find, replace))
os.replace(path + ".mutation-tmp", path)
EOF
}

# The build targets behind the tests a regular expression selects: the
# executables ctest runs. (A test that runs the qcar binary has its target
# depend on qcar, so qcar is rebuilt with it.)
targets_for() {
  ctest --test-dir "$build_dir" -N -R "$1" --show-only=json-v1 2>/dev/null | python3 -c '
import json, os, sys
tests = json.load(sys.stdin).get("tests", [])
print(" ".join(sorted({os.path.basename(t["command"][0]) for t in tests if t.get("command")})))'
}

# ---------------------------------------------------------------- the run
log="$journal/log.txt"
: >"$log"
rm -f "$journal/summary.txt.new"
start=$(date +%s)
declare -a names outcomes
caught=0 survived=0 failed=0
while IFS= read -r -d '' name && IFS= read -r -d '' file && IFS= read -r -d '' find &&
      IFS= read -r -d '' replace && IFS= read -r -d '' test; do
  t0=$(date +%s)
  targets=$(targets_for "$test")
  if [[ -z "$targets" ]]; then
    outcome="ERROR: no test matches '$test'"
  else
    cp -p "$source_dir/$file" "$journal/original"
    printf '%s' "$file" >"$journal/active"
    mutate "$file" "$find" "$replace"
    echo "=== $name: $file" >>"$log"
    # shellcheck disable=SC2086
    if ! cmake --build "$build_dir" -j"$jobs" --target $targets >>"$log" 2>&1; then
      outcome="ERROR: does not compile"
    elif ! ctest --test-dir "$build_dir" -R "$test" --timeout 600 >>"$log" 2>&1; then
      outcome="caught by $test"
    elif ! cmake --build "$build_dir" -j"$jobs" >>"$log" 2>&1; then
      outcome="ERROR: the full build fails"
    else
      ctest --test-dir "$build_dir" -LE long -j"$jobs" --stop-on-failure --timeout 600 >"$journal/suite.txt" 2>&1
      suite_status=$?
      cat "$journal/suite.txt" >>"$log"
      if [[ $suite_status -eq 0 ]]; then
        outcome="SURVIVED"
      else
        other=$(sed -n 's/^ *[0-9]*\/[0-9]* Test *#[0-9]*: \([^ ]*\) .*\*\*\*\(Failed\|Exception\|Timeout\).*/\1/p' \
                "$journal/suite.txt" | head -1)
        outcome="caught by another test (${other:-see the log}; expected $test)"
      fi
    fi
    restore
  fi
  case $outcome in
    caught*) caught=$((caught + 1)) ;;
    SURVIVED) survived=$((survived + 1)) ;;
    *) failed=$((failed + 1)) ;;
  esac
  printf '%-36s %-s (%ds)\n' "$name" "$outcome" "$(( $(date +%s) - t0 ))" | tee -a "$journal/summary.txt.new"
done <"$records"
mv -f "$journal/summary.txt.new" "$journal/summary.txt" 2>/dev/null

# Leave the build directory as the restored sources build it.
cmake --build "$build_dir" -j"$jobs" >>"$log" 2>&1 || echo "mutation_check: rebuilding the restored tree failed (see $log)"
total=$((caught + survived + failed))
echo "mutation check: $caught of $total caught, $survived survived, $failed errors" \
     "($(( $(date +%s) - start )) s; log $log)"
[[ $survived -eq 0 && $failed -eq 0 ]]
