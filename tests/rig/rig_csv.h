#pragma once
// The generated record as a rig CSV (tests/rig/rig_generator.h): units in
// the header, as a rig's logger would write them; each signal in the unit
// asked for (`units`, one symbol per column after t and road, SI factors
// given), so that the tests vary the units the reader has to handle. The
// travel is logged twice, as susp_travel (extension positive) and as
// susp_compression (its negative), as rigs log either.

#include <cstdio>
#include <string>

#include "tests/rig/rig_generator.h"

namespace qcar::testing {

struct RigCsvUnits {
  // symbol and SI factor per column
  std::string road = "mm";
  double road_si = 1e-3;
  std::string a = "m/s^2";
  double a_si = 1;
  std::string x = "mm";
  double x_si = 1e-3;
  std::string force = "N";
  double force_si = 1;
};

inline std::string RigCsv(const RigColumnsOut& r, const RigCsvUnits& u = {}) {
  std::string out = "t [s],road [" + u.road + "],a_s [" + u.a + "],a_u [" + u.a + "],x_s [" + u.x + "],x_u [" + u.x +
                    "],susp_travel [" + u.x + "],susp_compression [" + u.x + "],tire_force [" + u.force + "]\n";
  char line[512];
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", r.t[k], r.road[k] / u.road_si,
                  r.a_s[k] / u.a_si, r.a_u[k] / u.a_si, r.x_s[k] / u.x_si, r.x_u[k] / u.x_si, r.susp_travel[k] / u.x_si,
                  -r.susp_travel[k] / u.x_si, r.tire_force[k] / u.force_si);
    out += line;
  }
  return out;
}

}  // namespace qcar::testing
