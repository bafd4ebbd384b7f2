#pragma once
// Number and polynomial formatting for the paper report's markdown tables.

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace qcar::experiments {

inline std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "–";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

inline std::string General(double v, int digits = 4) {
  if (!std::isfinite(v)) return "–";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

// With its sign always shown: "+3.1", "−0.4" (a change in percent or points).
inline std::string Signed(double v, int decimals = 1) {
  if (!std::isfinite(v)) return "–";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%+.*f", decimals, v);
  return buffer;
}

inline std::string PolynomialText(const std::vector<double>& c, const char* var = "x") {
  std::string text;
  for (int k = static_cast<int>(c.size()) - 1; k >= 0; --k) {
    const double a = c[k];
    char term[64];
    if (k == 0) {
      std::snprintf(term, sizeof term, "%.4g", std::fabs(a));
    } else if (k == 1) {
      std::snprintf(term, sizeof term, "%.4g %s", std::fabs(a), var);
    } else {
      std::snprintf(term, sizeof term, "%.4g %s^%d", std::fabs(a), var, k);
    }
    if (text.empty()) {
      text = (a < 0 ? "−" : "") + std::string(term);
    } else {
      text += (a < 0 ? " − " : " + ") + std::string(term);
    }
  }
  return text;
}

}  // namespace qcar::experiments
