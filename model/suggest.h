#pragma once
// "Did you mean ...?": the nearest of a set of names to a misspelt one, for
// messages about unknown options, presets, units and choices.

#include <string>
#include <string_view>
#include <vector>

namespace qcar::model {

// The candidate nearest to `given` by optimal string alignment distance
// (insertions, deletions, substitutions and swaps of neighbours, each 1;
// letter case ignored), when it is close enough to be a slip: at most 1 edit
// for names up to 4 characters, else at most a third of the longer name's
// length, and never more than 3. A candidate that starts with `given`
// ("--x" for "--x-unit") also counts when `given` has 3 characters or more,
// and so does one within 3 edits that starts with the same two letters
// (leading dashes aside: "lite" for "light").
// "" when none is close. Ties go to the first candidate.
std::string NearestName(std::string_view given, const std::vector<std::string>& candidates);

// " (did you mean light?)" for NearestName, or "".
std::string DidYouMean(std::string_view given, const std::vector<std::string>& candidates);

}  // namespace qcar::model
