#pragma once
// The benchmark yardstick (a build of reference_rk4.cpp, not part of qcar),
// run beside qcar's own measurements in the same run: by `qcar bench
// --reference` and by the Google Benchmarks that compare against it
// (tests/rig/bench_rig). Never looked up by itself: the caller names it.

#include <cstdint>
#include <string>

namespace qcar::tools {

// True for a path ending in .cpp, .cc or .cxx: a source to compile first.
bool IsSourceFile(const std::string& path);

// Compiles the yardstick's source with the command in its header
// (c++ -O3 -march=native -fopenmp-simd; $CXX when set) into a fresh
// temporary directory, as an argument vector. Returns the binary's path.
// Failures are model::InputError naming `origin` (the option or variable).
std::string BuildReference(const std::string& source, const std::string& origin);

// Runs the yardstick as the argument vector PATH MODE MEMBERS STEPS (never
// through a shell: PATH may hold any characters) and reads its
// "msteps_per_s=X". A yardstick that cannot be run or prints no figure is
// bad input (model::InputError), named by `origin`.
double RunReference(const std::string& path, const std::string& origin, const std::string& mode, int members,
                    std::int64_t steps);

}  // namespace qcar::tools
