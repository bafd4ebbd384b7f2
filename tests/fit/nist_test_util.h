#pragma once
// The NIST StRD linear regression files (tests/data/nist/, see SOURCE.md
// there): a reader of their fixed layout and the log relative error used to
// score against their certified values. Shared by the accuracy and band tests.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace qcar::fit::testing {

struct NistProblem {
  std::string name;
  int degree = 0;
  bool through_origin = false;
  std::vector<double> coefficients;  // certified B0..Bk (B1.. for NoInt)
  std::vector<double> stddevs;       // certified standard deviations of the estimates
  double residual_sd = 0;
  double r2 = 0;
  std::vector<double> x, y;
};

inline std::vector<std::string> ReadLines(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot open " << path;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

// Parses the fixed StRD layout: "Certified Values (lines A to B)" and
// "Data (lines C to D)" in the header say where everything is.
inline NistProblem LoadNist(const std::string& name, int degree, bool through_origin) {
  NistProblem p;
  p.name = name;
  p.degree = degree;
  p.through_origin = through_origin;
  const auto lines = ReadLines(std::string(QCAR_TEST_DATA_DIR) + "/nist/" + name + ".dat");
  int cert_begin = 0, cert_end = 0, data_begin = 0, data_end = 0;
  for (const auto& line : lines) {
    if (line.find("Certified Values") != std::string::npos && line.find("lines") != std::string::npos) {
      std::sscanf(line.c_str() + line.find("lines"), "lines %d to %d", &cert_begin, &cert_end);
    }
    if (line.find("Data") == line.find_first_not_of(' ') && line.find("lines") != std::string::npos) {
      std::sscanf(line.c_str() + line.find("lines"), "lines %d to %d", &data_begin, &data_end);
    }
  }
  EXPECT_GT(cert_begin, 0);
  EXPECT_GT(data_begin, 0);
  for (int l = cert_begin; l <= cert_end; ++l) {
    std::istringstream s(lines[l - 1]);
    std::string first;
    s >> first;
    if (first.size() >= 2 && first[0] == 'B' && std::isdigit(static_cast<unsigned char>(first[1]))) {
      double value = 0, sd = 0;
      s >> value >> sd;
      p.coefficients.push_back(value);
      p.stddevs.push_back(sd);
    } else if (first == "Standard") {
      // "Residual" stands alone on the line before "Standard Deviation  value".
      std::string word;
      s >> word >> p.residual_sd;
    } else if (first == "R-Squared") {
      s >> p.r2;
    }
  }
  for (int l = data_begin; l <= data_end; ++l) {
    std::istringstream s(lines[l - 1]);
    double y = 0, x = 0;
    if (s >> y >> x) {
      p.y.push_back(y);
      p.x.push_back(x);
    }
  }
  return p;
}

// Log relative error clipped to [0, 15], or the absolute form for c = 0.
inline double Lre(double q, double c) {
  const double error = c == 0 ? std::fabs(q) : std::fabs(q - c) / std::fabs(c);
  if (error == 0) return 15.0;
  return std::clamp(-std::log10(error), 0.0, 15.0);
}

}  // namespace qcar::fit::testing
