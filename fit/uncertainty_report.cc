#include "fit/uncertainty_report.h"

#include <cmath>
#include <cstdio>

namespace qcar::fit {
namespace {

using nlohmann::json;

json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Format(double v, const char* format = "%.6g") {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

}  // namespace

json ParameterListJson(const ParameterUncertainty& u) {
  json list = json::array();
  for (const auto& p : u.parameters) {
    list.push_back({{"name", p.name},
                    {"value", Number(p.value)},
                    {"unit", p.unit},
                    {"stderr", Number(p.stderr_si)},
                    {"ci95", json::array({Number(p.interval[0]), Number(p.interval[1])})},
                    {"flags", p.flags}});
  }
  return list;
}

json CorrelationJson(const ParameterUncertainty& u) {
  json correlation = json::array();
  for (const auto& row : u.correlation) {
    json r = json::array();
    for (double v : row) r.push_back(Number(v));
    correlation.push_back(r);
  }
  return correlation;
}

json UncertaintyMethodJson(const ParameterUncertainty& u, const std::string& rows) {
  return {{"method", u.method},
          {"rows", rows},
          {"newey_west_lags", u.bandwidth},
          {"residual_lag1_autocorrelation", Number(u.residual_rho)},
          {"variance_ratio", Number(u.variance_ratio)},
          {"flags",
           {{"at_bound", "at a bound of its box: held there, one-sided interval [bound, bound + t_0.95 s]"},
            {"unidentifiable", "in a direction the data do not determine: no standard error"},
            {"rel_stderr_gt_1", "standard error larger than |value|: not distinguished from zero"},
            {"corr>0.99:NAME", "|correlation| with NAME above 0.99"},
            {"degree_at_maximum", "the polynomial degree is the largest tried"}}}};
}

std::string ParameterTableText(const ParameterUncertainty& u) {
  std::string out;
  for (const auto& p : u.parameters) {
    char line[512];
    std::string flags;
    for (const auto& f : p.flags) flags += (flags.empty() ? "" : ", ") + f;
    std::snprintf(line, sizeof line, "  %-34s %13s %-12s  stderr %10s  95 %%: [%s, %s]%s%s\n", p.name.c_str(),
                  Format(p.value).c_str(), p.unit.c_str(), Format(p.stderr_si, "%.3g").c_str(),
                  Format(p.interval[0]).c_str(), Format(p.interval[1]).c_str(), flags.empty() ? "" : "  ",
                  flags.c_str());
    out += line;
  }
  return out;
}

}  // namespace qcar::fit
