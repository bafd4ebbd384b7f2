// Fuzz harness: the identification record (fit/record_io.h, fit/record.h),
// as qcar identify reads its data and --validate files: the table, the
// columns by index with their header units, the checks of time and of the
// input's dimension, then the record built from them - segments from gaps
// and restarts, Savitzky-Golay or central-difference rates, the low-pass
// filter, decimation, edge trimming and the held-out blocks. The columns
// are time, input, output and (for the damper) displacement, in that order,
// as in the record seeds; each layout below is one way a user asks for them.

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "fit/record.h"
#include "fit/record_io.h"
#include "model/table.h"
#include "tests/fuzz/fuzz_harness.h"

namespace {

using qcar::fuzz::Require;
using qcar::fuzz::RunOneInput;
namespace fit = qcar::fit;
namespace model = qcar::model;

struct Layout {
  fit::RecordColumns columns;
  fit::RecordOptions options;
};

std::array<Layout, 4> Layouts() {
  std::array<Layout, 4> layouts;
  // qcar identify DATA --t 1 --x 2 --y 3 --component spring
  layouts[0].columns = {"2", "3", "1", {}, "", "", "", {}, {}, model::ComponentKind::kSpring, false};
  // ... --component damper --x-is-position --aux 4 --smooth-y --lowpass-hz 20 --decimate 2
  layouts[1].columns = {"2", "3", "1", {"4"}, "", "", "", {}, {}, model::ComponentKind::kDamper, true};
  layouts[1].options.smooth_output = true;
  layouts[1].options.lowpass_hz = 20;
  layouts[1].options.decimate = 2;
  // ... --component tire --central-differences --trim-edges 2 --sg-window 5
  layouts[2].columns = {"2", "3", "1", {}, "", "", "", {}, {}, model::ComponentKind::kTire, false};
  layouts[2].options.central_differences = true;
  layouts[2].options.trim_edges = 2;
  layouts[2].options.differentiator.window = 5;
  // qcar identify DATA --x 1 --y 2 (no time: a static record)
  layouts[3].columns = {"1", "2", "", {}, "", "", "", {}, {}, model::ComponentKind::kGeneric, false};
  return layouts;
}

void CheckRecord(const fit::Record& record) {
  const std::size_t n = record.y.size();
  Require(n >= 2 && record.samples.size() == n && record.role.size() == n, "one sample, output and flag per row");
  Require(!record.segment_starts.empty() && record.segment_starts.front() == 0 &&
              std::is_sorted(record.segment_starts.begin(), record.segment_starts.end()) &&
              record.segment_starts.back() < record.size(),
          "segments start at 0 and ascend within the record");
  Require(record.FitRows().size() + record.SelectRows().size() + record.TestRows().size() == n,
          "every row fits, selects or tests");
  for (std::size_t i = 0; i < n; ++i) {
    const auto& s = record.samples[i];
    Require(std::isfinite(s.x) && std::isfinite(s.rate) && std::isfinite(s.motion) &&
                std::isfinite(s.displacement) && std::isfinite(record.y[i]) && s.dt >= 0,
            "finite samples and non-negative steps (row " + std::to_string(i) + ")");
  }
}

void Exercise(const model::Table& table, const Layout& layout) {
  const fit::RecordInput input = fit::ReadRecordInput(table, layout.columns);
  (void)fit::ReadRecordUnits(table, layout.columns);
  Require(input.x.size() == input.y.size() && (input.t.empty() || input.t.size() == input.x.size()) &&
              (input.displacement.empty() || input.displacement.size() == input.x.size()),
          "columns of one length");
  // qcar identify refuses fewer distinct inputs than a line needs before
  // it builds the record.
  std::vector<double> x = input.x;
  std::sort(x.begin(), x.end());
  if (std::unique(x.begin(), x.end()) - x.begin() < 3) return;
  fit::Record record;
  try {
    record = fit::BuildRecord(input, layout.options);
  } catch (const std::invalid_argument&) {
    // The documented complaints about the data (a cutoff at or above half a
    // segment's sampling rate, trimming or decimation that leaves too few
    // samples), which qcar identify reports as bad input.
    return;
  }
  CheckRecord(record);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::array<Layout, 4> layouts = Layouts();
  const std::string text = qcar::fuzz::AsText(data, size);
  RunOneInput([&] {
    // As `qcar identify --assume-si`: a column without a unit is SI, so that
    // unitless inputs reach the record code (the missing-unit error itself
    // is tested in tests/model/test_table.cc).
    model::CsvOptions options;
    options.assume_si = true;
    const model::Table table = model::ParseTable(text, "record.csv", options);
    for (const Layout& layout : layouts) RunOneInput([&] { Exercise(table, layout); });
  });
  return 0;
}
