// The Bouc-Wen benchmark's training data, generated the way its document
// and example script (BoucWen_ExampleIntegration.m, Noel and Schoukens 2015)
// describe, with qcar's own simulator doing the integration:
//
//   bouc_wen_data input --seed S --out INPUT.csv
//     one random-phase multisine period designed at the integration rate,
//     15 kHz (N = 8192 samples at 750 Hz, upsampling 20: 163840 points), all
//     lines of the grid f = k 15000 / 163840 Hz with k from floor(5 / df) to
//     ceil(150 / df), unit amplitude, phases uniform in [0, 2 pi) drawn from
//     std::mt19937_64(S) with 53-bit fractions; scaled to 50 N RMS; repeated
//     6 times (5 periods plus one that the decimation filter's edge spoils).
//   qcar predict bouc_wen_truth.json INPUT.csv --input 1 --fs 15000 --initial-state rest --out Y.csv
//     (run.sh) the published model integrated at 15 kHz from rest.
//   bouc_wen_data assemble --input INPUT.csv --response Y.csv --noise-seed S
//             --multisine val_multisine.csv --sinesweep val_sinesweep.csv --out ALL.csv
//     decimation to 750 Hz: the response through qcar's zero-phase anti-alias
//     low-pass (fit/lowpass.h: Butterworth order 8 at 300 Hz, forward and
//     backward) and every 20th sample, the input every 20th sample (as the
//     script's downsample); the last period dropped; Gaussian noise of
//     8e-3 mm RMS added to the output (white at 750 Hz, i.e. band-limited to
//     0-375 Hz), from std::mt19937_64(noise seed) and libstdc++'s
//     normal_distribution; then the two official validation sets appended
//     unchanged. Rows: training [0, 40960), multisine [40960, 49152),
//     sinesweep [49152, 202152).

#include <cmath>
#include <complex>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <unsupported/Eigen/FFT>

#include "fit/lowpass.h"
#include "model/error.h"
#include "model/output_file.h"
#include "model/table.h"

namespace {

constexpr int kPeriod = 8192;      // samples per period at 750 Hz
constexpr int kUpsample = 20;      // integration at 15 kHz
constexpr int kPeriods = 5 + 1;    // plus one for the filter's edge
constexpr double kRate = 750.0;
constexpr double kRms = 50.0;      // N
constexpr double kNoiseRms = 8e-6; // m (8e-3 mm)

std::string Number(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

std::string Argument(int argc, char** argv, const std::string& name) {
  for (int i = 2; i + 1 < argc; ++i) {
    if (argv[i] == name) return argv[i + 1];
  }
  throw std::invalid_argument("missing " + name);
}

std::vector<double> Column(const std::string& path, const std::string& column) {
  const qcar::model::Table table = qcar::model::ReadTable(path);
  return qcar::model::SelectColumn(table, column, std::nullopt, std::nullopt).values;
}

int Input(int argc, char** argv) {
  const auto seed = static_cast<std::uint64_t>(std::stoull(Argument(argc, argv, "--seed")));
  const int n = kPeriod * kUpsample;
  const double fs = kRate * kUpsample;
  const double df = fs / n;
  const int first = static_cast<int>(std::floor(5.0 / df)), last = static_cast<int>(std::ceil(150.0 / df));
  std::mt19937_64 random(seed);
  std::vector<std::complex<double>> spectrum(static_cast<std::size_t>(n), 0.0);
  for (int k = first; k <= last; ++k) {
    const double phase = 2 * std::numbers::pi * std::generate_canonical<double, 53>(random);
    spectrum[static_cast<std::size_t>(k)] = std::polar(1.0, phase);
  }
  // u = 2 Re(ifft(U)): the real signal with these one-sided lines.
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> time;
  fft.inv(time, spectrum);
  std::vector<double> u(static_cast<std::size_t>(n));
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    u[static_cast<std::size_t>(i)] = 2 * time[static_cast<std::size_t>(i)].real();
    sum += u[static_cast<std::size_t>(i)];
  }
  const double mean = sum / n;
  for (double v : u) sum2 += (v - mean) * (v - mean);
  const double scale = kRms / std::sqrt(sum2 / (n - 1));  // MATLAB's std
  std::ostringstream csv;
  csv << "# Bouc-Wen benchmark training input: random-phase multisine 5-150 Hz, " << kRms << " N RMS, seed "
      << seed << ", designed at " << fs << " Hz, " << kPeriods << " periods of " << n << " samples\n";
  csv << "u [N]\n";
  for (int p = 0; p < kPeriods; ++p) {
    for (double v : u) csv << Number(v * scale) << "\n";
  }
  qcar::model::WriteOutputFile(Argument(argc, argv, "--out"), csv.str(), {false, "--out"});
  return 0;
}

int Assemble(int argc, char** argv) {
  const std::vector<double> u_fine = Column(Argument(argc, argv, "--input"), "u");
  const std::vector<double> y_fine = Column(Argument(argc, argv, "--response"), "y");
  if (u_fine.size() != y_fine.size() || u_fine.size() != static_cast<std::size_t>(kPeriods * kPeriod * kUpsample)) {
    throw std::invalid_argument("the input and the response must have " +
                                std::to_string(kPeriods * kPeriod * kUpsample) + " rows");
  }
  const std::vector<double> y = qcar::fit::Decimate(y_fine, kUpsample);
  const auto seed = static_cast<std::uint64_t>(std::stoull(Argument(argc, argv, "--noise-seed")));
  std::mt19937_64 random(seed);
  std::normal_distribution<double> noise(0.0, kNoiseRms);
  std::ostringstream csv;
  csv << "# Bouc-Wen benchmark: rows [0, 40960) training (generated by qcar, see bouc_wen_data.cc; noise "
      << kNoiseRms << " m RMS, seed " << seed << "), [40960, 49152) val_multisine, [49152, 202152) val_sinesweep\n";
  csv << "u [N],y [m]\n";
  const int keep = (kPeriods - 1) * kPeriod;
  for (int i = 0; i < keep; ++i) {
    csv << Number(u_fine[static_cast<std::size_t>(i) * kUpsample]) << ","
        << Number(y[static_cast<std::size_t>(i)] + noise(random)) << "\n";
  }
  for (const char* set : {"--multisine", "--sinesweep"}) {
    const std::string path = Argument(argc, argv, set);
    const std::vector<double> u = Column(path, "u_N"), yv = Column(path, "y_m");
    for (std::size_t i = 0; i < u.size(); ++i) csv << Number(u[i]) << "," << Number(yv[i]) << "\n";
  }
  qcar::model::WriteOutputFile(Argument(argc, argv, "--out"), csv.str(), {false, "--out"});
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string command = argc > 1 ? argv[1] : "";
    if (command == "input") return Input(argc, argv);
    if (command == "assemble") return Assemble(argc, argv);
    std::cerr << "usage: bouc_wen_data input --seed S --out INPUT.csv\n"
                 "       bouc_wen_data assemble --input INPUT.csv --response Y.csv --noise-seed S "
                 "--multisine M.csv --sinesweep S.csv --out ALL.csv\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "bouc_wen_data: error: " << e.what() << "\n";
    return 2;
  }
}
