#include "model/suggest.h"

#include <algorithm>
#include <cctype>

namespace qcar::model {
namespace {

char Lower(char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); }

std::size_t Distance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = Lower(a[i - 1]) == Lower(b[j - 1]) ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && Lower(a[i - 1]) == Lower(b[j - 2]) && Lower(a[i - 2]) == Lower(b[j - 1])) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

// The name without leading dashes ("x-unit" for "--x-unit").
std::string_view Core(std::string_view name) {
  const std::size_t first = name.find_first_not_of('-');
  return first == std::string_view::npos ? std::string_view() : name.substr(first);
}

// How many leading letters of the two cores agree (letter case ignored).
std::size_t CommonStart(std::string_view a, std::string_view b) {
  const std::string_view x = Core(a), y = Core(b);
  std::size_t n = 0;
  while (n < x.size() && n < y.size() && Lower(x[n]) == Lower(y[n])) ++n;
  return n;
}

}  // namespace

std::string NearestName(std::string_view given, const std::vector<std::string>& candidates) {
  if (given.empty() || given.size() > 100) return "";
  std::string best;
  std::size_t best_distance = 0;
  for (const std::string& candidate : candidates) {
    if (candidate == given) continue;
    std::size_t distance = Distance(given, candidate);
    const std::size_t longer = std::max(given.size(), candidate.size());
    const std::size_t allowed = longer <= 4 ? 1 : std::min<std::size_t>(3, longer / 3);
    const bool prefix = given.size() >= 3 && candidate.size() > given.size() &&
                        std::equal(given.begin(), given.end(), candidate.begin(),
                                   [](char x, char y) { return Lower(x) == Lower(y); });
    // "lite" for "light": a short name misspelt by sound keeps its first letters.
    const bool same_start = distance <= 3 && distance < Core(given).size() && CommonStart(given, candidate) >= 2;
    if (distance > allowed && !prefix && !same_start) continue;
    if (prefix) distance = std::min(distance, allowed);
    if (best.empty() || distance < best_distance) {
      best = candidate;
      best_distance = distance;
    }
  }
  return best;
}

std::string DidYouMean(std::string_view given, const std::vector<std::string>& candidates) {
  const std::string nearest = NearestName(given, candidates);
  return nearest.empty() ? "" : " (did you mean " + nearest + "?)";
}

}  // namespace qcar::model
