#include "fit/record.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace qcar::fit {

bool RecordOptions::IsValid(std::string* error) const {
  if (!differentiator.IsValid(error)) return false;
  if (!(gap_factor > 1)) {
    if (error) *error = "gap factor must be > 1";
    return false;
  }
  if (holdout_blocks < (test_blocks ? 3 : 2)) {
    if (error) *error = test_blocks ? "holdout blocks must be >= 3 (fit, select and test blocks)"
                                    : "holdout blocks must be >= 2";
    return false;
  }
  if (!split.empty()) {
    double sum = 0;
    for (double f : split) {
      if (!(f >= 0) || !std::isfinite(f)) {
        if (error) *error = "split fractions must be >= 0";
        return false;
      }
      sum += f;
    }
    if (split.size() != 3 || !(split[0] > 0) || !(split[1] > 0) || std::abs(sum - 1) > 1e-6) {
      if (error) *error = "split needs three fractions FIT,SELECT,TEST with FIT, SELECT > 0, summing to 1";
      return false;
    }
  }
  if (!(lowpass_hz >= 0) || !std::isfinite(lowpass_hz)) {
    if (error) *error = "low-pass cutoff must be >= 0 Hz";
    return false;
  }
  if (lowpass_order < 1 || lowpass_order > 12) {
    if (error) *error = "low-pass order must be 1..12";
    return false;
  }
  if (trim_edges < 0) {
    if (error) *error = "trimmed edge samples must be >= 0";
    return false;
  }
  if (decimate < 1) {
    if (error) *error = "decimation factor must be >= 1";
    return false;
  }
  return true;
}

namespace {
std::vector<int> RowsWith(const std::vector<RowRole>& role, RowRole a, RowRole b) {
  std::vector<int> rows;
  for (std::size_t i = 0; i < role.size(); ++i) {
    if (role[i] == a || role[i] == b) rows.push_back(static_cast<int>(i));
  }
  return rows;
}
}  // namespace

std::vector<int> Record::FitRows() const { return RowsWith(role, RowRole::kFit, RowRole::kFit); }
std::vector<int> Record::SelectRows() const { return RowsWith(role, RowRole::kSelect, RowRole::kSelect); }
std::vector<int> Record::TestRows() const { return RowsWith(role, RowRole::kTest, RowRole::kTest); }
std::vector<int> Record::ModelRows() const { return RowsWith(role, RowRole::kFit, RowRole::kSelect); }

std::vector<int> Record::AllRows() const {
  std::vector<int> rows(y.size());
  for (int i = 0; i < size(); ++i) rows[i] = i;
  return rows;
}

std::vector<Record::Fold> Record::Folds() const {
  if (fold.empty()) return {{FitRows(), SelectRows()}};
  std::vector<Fold> out(static_cast<std::size_t>(folds));
  for (int i = 0; i < size(); ++i) {
    if (role[i] == RowRole::kTest) continue;
    for (int f = 0; f < folds; ++f) {
      (fold[i] == f ? out[f].held_out : out[f].fit).push_back(i);
    }
  }
  return out;
}

std::vector<double> Record::X() const {
  std::vector<double> x;
  x.reserve(samples.size());
  for (const auto& s : samples) x.push_back(s.x);
  return x;
}

std::pair<int, int> Record::LongestSegment() const {
  int begin = 0, length = 0;
  for (std::size_t s = 0; s < segment_starts.size(); ++s) {
    const int end = s + 1 < segment_starts.size() ? segment_starts[s + 1] : size();
    if (end - segment_starts[s] > length) {
      begin = segment_starts[s];
      length = end - segment_starts[s];
    }
  }
  return {begin, length};
}

namespace {

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

std::vector<double> Slice(const std::vector<double>& v, int begin, int end) {
  return {v.begin() + begin, v.begin() + end};
}

}  // namespace

Record BuildRecord(const RecordInput& in, const RecordOptions& options) {
  if (std::string error; !options.IsValid(&error)) throw std::invalid_argument(error);
  int n = static_cast<int>(in.x.size());
  if (in.y.size() != in.x.size() || (!in.t.empty() && in.t.size() != in.x.size()) ||
      (!in.displacement.empty() && in.displacement.size() != in.x.size()) ||
      (!in.schedule.empty() && in.schedule.size() != in.x.size())) {
    throw std::invalid_argument("BuildRecord: columns of different lengths");
  }
  if (n < 2) throw std::invalid_argument("BuildRecord: fewer than 2 samples");
  if (in.x_is_position && in.t.empty()) {
    throw std::invalid_argument("BuildRecord: a position input needs time");
  }
  const bool has_time = !in.t.empty();
  if ((options.lowpass_hz > 0 || options.decimate > 1 || options.trim_edges > 0) && !has_time) {
    throw std::invalid_argument("BuildRecord: low-pass filtering, decimation and edge trimming need time");
  }

  Record record;
  record.y = in.y;
  record.schedule = in.schedule;
  record.schedule_input = in.schedule.empty() ? "" : in.schedule_input;
  record.schedule_unit = in.schedule.empty() ? "" : in.schedule_unit;
  record.output_to_si = in.output_to_si;
  record.samples.resize(n);

  // Segments.
  double dt_median = 0;
  record.segment_starts = {0};
  if (has_time) {
    std::vector<double> steps;
    for (int i = 1; i < n; ++i) steps.push_back(in.t[i] - in.t[i - 1]);
    std::vector<double> positive;
    for (double s : steps) {
      if (s > 0) positive.push_back(s);
    }
    dt_median = Median(positive);
    for (int i = 1; i < n; ++i) {
      const double step = in.t[i] - in.t[i - 1];
      if (!(step > 0) || step > options.gap_factor * dt_median) record.segment_starts.push_back(i);
    }
  }
  std::vector<int> bounds = record.segment_starts;
  bounds.push_back(n);

  std::vector<double> x(n), rate(n, 0.0), position(n, 0.0);
  for (std::size_t seg = 0; seg + 1 < bounds.size(); ++seg) {
    const int begin = bounds[seg], end = bounds[seg + 1];
    double dt = 0;
    if (has_time) {
      std::vector<double> steps;
      for (int i = begin + 1; i < end; ++i) steps.push_back(in.t[i] - in.t[i - 1]);
      dt = steps.empty() ? dt_median : Median(steps);
    }
    std::vector<double> raw = Slice(in.x, begin, end);
    if (options.lowpass_hz > 0) {
      const double cutoff = options.lowpass_hz * dt;
      if (!(cutoff < 0.5)) {
        throw std::invalid_argument("low-pass cutoff " + std::to_string(options.lowpass_hz) +
                                    " Hz is not below half the sampling frequency (" +
                                    std::to_string(0.5 / dt) + " Hz)");
      }
      const LowPassFilter filter = ButterworthLowPass(options.lowpass_order, cutoff);
      raw = FiltFilt(filter, raw);
      const std::vector<double> filtered_y = FiltFilt(filter, Slice(in.y, begin, end));
      for (int i = begin; i < end; ++i) record.y[i] = filtered_y[i - begin];
    }
    std::vector<double> value = raw, derivative(raw.size(), 0.0);
    if (in.x_is_position && options.central_differences) {
      value = CentralDifference(raw, dt);
      derivative = CentralDifference(value, dt);
    } else if (in.x_is_position) {
      value = SavitzkyGolay(raw, dt, 1, options.differentiator);
      derivative = SavitzkyGolay(raw, dt, 2, options.differentiator);
    } else if (has_time && options.central_differences) {
      derivative = CentralDifference(raw, dt);
    } else if (has_time) {
      derivative = SavitzkyGolay(raw, dt, 1, options.differentiator);
    }
    for (int i = begin; i < end; ++i) {
      x[i] = value[i - begin];
      rate[i] = derivative[i - begin];
    }
    if (options.smooth_output && has_time) {
      const std::vector<double> smoothed =
          SavitzkyGolay(Slice(record.y, begin, end), dt, 0, options.differentiator);
      for (int i = begin; i < end; ++i) record.y[i] = smoothed[i - begin];
    }
    // Displacement.
    if (!in.displacement.empty()) {
      for (int i = begin; i < end; ++i) position[i] = in.displacement[i];
    } else if (in.x_is_position || in.input != model::Dimension::kVelocity) {
      for (int i = begin; i < end; ++i) position[i] = in.x[i];
    } else if (has_time) {
      double sum = 0;
      for (int i = begin + 1; i < end; ++i) {
        position[i] = position[i - 1] + 0.5 * (x[i] + x[i - 1]) * (in.t[i] - in.t[i - 1]);
      }
      for (int i = begin; i < end; ++i) sum += position[i];
      const double mean = sum / (end - begin);
      for (int i = begin; i < end; ++i) position[i] -= mean;
    }
  }

  const model::Dimension input = in.x_is_position ? model::Dimension::kVelocity : in.input;
  const bool velocity_input = input == model::Dimension::kVelocity;
  std::vector<double> t = in.t, motion_sign;
  if (options.decimate > 1 || options.trim_edges > 0) {
    const int k = options.decimate, trim = options.trim_edges;
    // IDIM's sign column: sign(motion) at the full rate, decimated in
    // parallel (model/effects/coulomb_sign.h).
    std::vector<double> full_sign;
    if (k > 1) {
      full_sign.resize(x.size());
      for (std::size_t i = 0; i < x.size(); ++i) full_sign[i] = model::effects::Sign(velocity_input ? x[i] : rate[i]);
    }
    std::vector<double> t2, x2, rate2, position2, y2, schedule2;
    std::vector<int> starts;
    for (std::size_t seg = 0; seg + 1 < bounds.size(); ++seg) {
      const int begin = bounds[seg] + trim, end = bounds[seg + 1] - trim;
      if (end - begin < 2) {
        throw std::invalid_argument("trimming " + std::to_string(trim) + " samples at each end leaves segment " +
                                    std::to_string(seg + 1) + " with fewer than 2 samples");
      }
      starts.push_back(static_cast<int>(y2.size()));
      const auto append = [&](std::vector<double>& out, const std::vector<double>& v) {
        const std::vector<double> d = Decimate(Slice(v, begin, end), k);
        out.insert(out.end(), d.begin(), d.end());
      };
      append(x2, x);
      append(rate2, rate);
      append(position2, position);
      append(y2, record.y);
      if (!in.schedule.empty()) append(schedule2, in.schedule);
      if (k > 1) append(motion_sign, full_sign);
      for (int i = begin; i < end; i += k) t2.push_back(in.t[i]);
    }
    t = std::move(t2);
    x = std::move(x2);
    rate = std::move(rate2);
    position = std::move(position2);
    record.y = std::move(y2);
    record.schedule = std::move(schedule2);
    record.segment_starts = starts;
    n = static_cast<int>(record.y.size());
    bounds = starts;
    bounds.push_back(n);
    record.samples.assign(static_cast<std::size_t>(n), {});
    dt_median *= k;
  }
  for (std::size_t seg = 0; seg + 1 < bounds.size(); ++seg) {
    const int begin = bounds[seg], end = bounds[seg + 1];
    for (int i = begin; i < end; ++i) {
      auto& s = record.samples[i];
      s.segment_start = i == begin;
      s.t = has_time ? t[i] : 0;
      s.dt = (has_time && i > begin) ? t[i] - t[i - 1] : 0;
    }
  }

  for (int i = 0; i < n; ++i) {
    auto& s = record.samples[i];
    s.x = x[i];
    s.rate = rate[i];
    s.motion = velocity_input ? x[i] : rate[i];
    if (!motion_sign.empty()) s.motion_sign = motion_sign[i];
    s.motion_previous = s.segment_start ? s.motion : record.samples[i - 1].motion;
    s.displacement = position[i];
    s.y = record.y[i];
  }

  // Traits.
  auto& tr = record.traits;
  tr.component = in.component;
  tr.input = input;
  tr.has_time = has_time;
  tr.has_motion = velocity_input || has_time;
  tr.has_displacement = !in.displacement.empty() || !velocity_input || has_time;
  tr.x_min = *std::min_element(x.begin(), x.end());
  tr.x_max = *std::max_element(x.begin(), x.end());
  tr.y_min = *std::min_element(record.y.begin(), record.y.end());
  tr.y_max = *std::max_element(record.y.begin(), record.y.end());
  for (int i = 0; i < n; ++i) {
    tr.motion_scale = std::max(tr.motion_scale, std::abs(record.samples[i].motion));
    tr.rate_scale = std::max(tr.rate_scale, std::abs(rate[i]));
  }
  for (std::size_t seg = 0; seg + 1 < bounds.size(); ++seg) {
    const auto [lo, hi] = std::minmax_element(position.begin() + bounds[seg], position.begin() + bounds[seg + 1]);
    tr.displacement_scale = std::max(tr.displacement_scale, 0.5 * (*hi - *lo));
  }
  if (has_time) {
    tr.t_min = *std::min_element(t.begin(), t.end());
    tr.t_max = *std::max_element(t.begin(), t.end());
    tr.dt_median = dt_median;
  }
  tr.decimate = options.decimate;

  if (!record.schedule.empty()) {
    const auto [lo, hi] = std::minmax_element(record.schedule.begin(), record.schedule.end());
    record.schedule_min = *lo;
    record.schedule_max = *hi;
  }

  // Roles.
  record.role.assign(n, RowRole::kFit);
  if (!options.split.empty()) {
    const int fit_end = static_cast<int>(std::lround(options.split[0] * n));
    const int select_end = static_cast<int>(std::lround((options.split[0] + options.split[1]) * n));
    for (int i = fit_end; i < n; ++i) record.role[i] = i < select_end ? RowRole::kSelect : RowRole::kTest;
    record.fold.assign(n, -1);
    for (int i = fit_end; i < select_end; ++i) record.fold[i] = 0;
    return record;
  }
  const int blocks = options.holdout_blocks;
  const int selectable = options.test_blocks ? blocks - 1 : blocks;
  record.fold.assign(n, -1);
  record.folds = selectable;
  const auto mark = [&](int begin, int length, int block, RowRole role, int fold) {
    const int from = begin + static_cast<int>(static_cast<long>(length) * block / blocks);
    const int to = begin + static_cast<int>(static_cast<long>(length) * (block + 1) / blocks);
    for (int i = from; i < to; ++i) {
      record.role[i] = role;
      record.fold[i] = fold;
    }
  };
  for (std::size_t seg = 0; seg + 1 < bounds.size(); ++seg) {
    const int begin = bounds[seg], length = bounds[seg + 1] - bounds[seg];
    const int first = static_cast<int>((seg + 2) % static_cast<std::size_t>(selectable));
    for (int block = 0; block < selectable; ++block) {
      mark(begin, length, block, block == first ? RowRole::kSelect : RowRole::kFit,
           (block - first + selectable) % selectable);
    }
    if (options.test_blocks) mark(begin, length, blocks - 1, RowRole::kTest, -1);
  }
  return record;
}

namespace {
// The record's traits, units, schedule and fold count, with no samples: what
// a copy of some of its samples starts from.
Record WithoutSamples(const Record& record) {
  Record out;
  out.traits = record.traits;
  out.folds = record.folds;
  out.output_to_si = record.output_to_si;
  out.schedule_input = record.schedule_input;
  out.schedule_unit = record.schedule_unit;
  out.schedule_min = record.schedule_min;
  out.schedule_max = record.schedule_max;
  return out;
}

// Row i of `record` appended to `out`, with `sample` for its sample (the
// copy's own dt and segment start).
void AppendRow(const Record& record, int i, const model::effects::Sample& sample, Record* out) {
  const auto at = static_cast<std::size_t>(i);
  if (sample.segment_start) out->segment_starts.push_back(out->size());
  out->samples.push_back(sample);
  out->y.push_back(record.y[at]);
  out->role.push_back(record.role[at]);
  if (!record.fold.empty()) out->fold.push_back(record.fold[at]);
  if (!record.schedule.empty()) out->schedule.push_back(record.schedule[at]);
}
}  // namespace

Record ScreeningCopy(const Record& record, int max_model_rows) {
  const int n = record.size();
  const auto model_rows =
      static_cast<int>(std::count_if(record.role.begin(), record.role.end(), [](RowRole r) { return r != RowRole::kTest; }));
  if (max_model_rows < 1 || model_rows <= max_model_rows) return record;
  const double keep = static_cast<double>(max_model_rows) / model_rows;
  const auto fold_of = [&](int i) { return record.fold.empty() ? 0 : record.fold[static_cast<std::size_t>(i)]; };
  Record out = WithoutSamples(record);
  for (int begin = 0; begin < n;) {
    int end = begin + 1;
    while (end < n && !record.samples[static_cast<std::size_t>(end)].segment_start &&
           record.role[static_cast<std::size_t>(end)] == record.role[static_cast<std::size_t>(begin)] &&
           fold_of(end) == fold_of(begin)) {
      ++end;
    }
    if (record.role[static_cast<std::size_t>(begin)] != RowRole::kTest) {
      const int length = end - begin;
      const int take = std::min(length, std::max(2, static_cast<int>(std::ceil(keep * length))));
      for (int i = begin; i < begin + take; ++i) {
        model::effects::Sample sample = record.samples[static_cast<std::size_t>(i)];
        if (i == begin) {  // as BuildRecord starts a segment
          sample.segment_start = true;
          sample.dt = 0;
          sample.motion_previous = sample.motion;
        }
        AppendRow(record, i, sample, &out);
      }
    }
    begin = end;
  }
  return out;
}

Record ThinnedCopy(const Record& record, int max_samples) {
  const int n = record.size();
  if (max_samples < 1 || n <= max_samples) return record;
  const int factor = (n + max_samples - 1) / max_samples;
  Record out = WithoutSamples(record);
  int since = 0;  // samples since the last kept one of the segment
  for (int i = 0; i < n; ++i) {
    const model::effects::Sample& s = record.samples[static_cast<std::size_t>(i)];
    if (s.segment_start) {
      since = 0;
    } else if (++since < factor) {
      continue;
    }
    model::effects::Sample kept = s;
    if (!s.segment_start) {
      const model::effects::Sample& before = out.samples.back();
      kept.dt = s.t - before.t;
      kept.motion_previous = before.motion;
      since = 0;
    }
    AppendRow(record, i, kept, &out);
  }
  return out;
}

}  // namespace qcar::fit
