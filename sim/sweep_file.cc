#include "sim/sweep_file.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "model/error.h"

namespace qcar::sim {
namespace {

// The first line of every output file: what the rows belong to. Resume and
// merge compare it.
std::string IdentityLine(const SweepSpec& spec, const Shard& shard) {
  return "# qcar sweep: spec=" + std::filesystem::path(spec.source).filename().string() + " sha256=" + spec.sha256 +
         " runs=" + std::to_string(spec.RunCount()) + " shard=" + std::to_string(shard.index) + "/" +
         std::to_string(shard.count);
}

std::string Header(const SweepSpec& spec) {
  std::string h = "run";
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "," + text chains here.
  const auto column = [&h](const std::string& name, const std::string& unit) {
    h += ',';
    h += name;
    h += " [";
    h += unit;
    h += ']';
  };
  for (const SweepAxis& a : spec.axes) column(a.parameter, ParameterUnit(a.parameter));
  for (const MetricDefinition* m : spec.metrics) column(m->key, m->unit);
  h += ",status,error\n";
  return h;
}

std::string Quote(const std::string& text) {
  std::string q = "\"";
  for (char c : text) {
    if (c == '"') q += '"';
    q += c == '\n' ? ' ' : c;
  }
  return q + "\"";
}

// "# qcar sweep: spec=... sha256=H runs=N shard=i/n" -> its fields.
std::map<std::string, std::string> IdentityFields(const std::string& line, const std::string& file) {
  const std::string prefix = "# qcar sweep: ";
  if (line.rfind(prefix, 0) != 0) throw model::InputError(file, 1, "", "not a qcar sweep result file");
  std::map<std::string, std::string> fields;
  std::stringstream stream(line.substr(prefix.size()));
  std::string item;
  while (stream >> item) {
    const std::size_t eq = item.find('=');
    if (eq != std::string::npos) fields[item.substr(0, eq)] = item.substr(eq + 1);
  }
  for (const char* key : {"spec", "sha256", "runs", "shard"}) {
    if (!fields.count(key)) throw model::InputError(file, 1, key, "missing in the identity line");
  }
  return fields;
}

}  // namespace

bool ParseShard(const std::string& text, Shard& s, std::string& error) {
  const std::size_t slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t used = 0;
    s.index = std::stoll(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("index");
    s.count = std::stoll(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw std::invalid_argument("count");
  } catch (const std::exception&) {
    error = "expected i/N with 0 <= i < N, e.g. 3/8, got '" + text + "'";
    return false;
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count) {
    error = "expected i/N with 0 <= i < N (0-based, as Slurm's array index), got '" + text + "'";
    return false;
  }
  return true;
}

std::string SweepPreamble(const SweepSpec& spec, const Shard& shard) {
  std::string preamble = IdentityLine(spec, shard);
  preamble += "\n# one row per run; SI units in brackets ([1]: dimensionless, [-]: text); status ok|diverged|failed\n";
  preamble += Header(spec);
  return preamble;
}

const char* SweepStatus(const SweepRunResult& result) {
  if (result.ok) return "ok";
  return result.error.rfind("the simulation diverged", 0) == 0 ? "diverged" : "failed";
}

std::string SweepRow(const SweepSpec& spec, const SweepRunResult& result) {
  std::string row = std::to_string(result.run);
  for (const SweepValue& v : result.values) {
    row += ',';
    row += FormatSweepValue(v);
  }
  for (const MetricDefinition* m : spec.metrics) {
    row += ",";
    if (!result.ok) continue;
    if (const std::optional<double> value = m->value(result.metrics)) row += FormatSweepValue(*value);
  }
  row += ',';
  row += SweepStatus(result);
  row += ',';
  if (!result.ok) row += Quote(result.error);
  row += '\n';
  return row;
}

std::int64_t SweepRowIndex(const std::string& line) {
  const std::size_t comma = line.find(',');
  if (comma == 0 || comma == std::string::npos || comma > 18) return -1;
  std::int64_t n = 0;
  for (std::size_t i = 0; i < comma; ++i) {
    if (line[i] < '0' || line[i] > '9') return -1;
    n = n * 10 + (line[i] - '0');
  }
  return n;
}

std::string SweepRowStatus(const std::string& line) {
  // The ERROR cell is last: empty, or quoted (its quotes come in pairs, so
  // the opening one is the first quote after the last comma outside quotes).
  std::size_t end = line.size();
  if (end > 0 && line[end - 1] == '"') {
    bool quoted = false;
    std::size_t start = std::string::npos;
    for (std::size_t i = 0; i < line.size(); ++i) {
      if (line[i] == '"') quoted = !quoted;
      else if (line[i] == ',' && !quoted) start = i;
    }
    end = start;
  } else {
    end = line.rfind(',');
  }
  if (end == std::string::npos || end == 0) return "";
  const std::size_t begin = line.rfind(',', end - 1);
  if (begin == std::string::npos) return "";
  return line.substr(begin + 1, end - begin - 1);
}

std::vector<std::string> SplitLines(const std::string& text, std::size_t* complete_bytes) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') {
      lines.push_back(text.substr(start, i - start));
      start = i + 1;
    }
  }
  if (complete_bytes) *complete_bytes = start;
  return lines;
}

std::string MergeSweepShards(const std::vector<SweepFile>& files, const std::string& out_name) {
  std::map<std::string, std::string> identity;
  std::vector<std::string> rest;  // preamble lines after the identity line
  std::map<std::int64_t, std::pair<std::string, std::string>> rows;  // run -> (row, file)
  std::int64_t shard_count = 0;
  std::set<std::int64_t> shards_seen;
  for (const SweepFile& input : files) {
    const std::string& file = input.name;
    const std::string& text = input.text;
    std::size_t complete = 0;
    const std::vector<std::string> lines = SplitLines(text, &complete);
    if (complete != text.size()) throw model::InputError(file, static_cast<int>(lines.size() + 1), "", "torn last line");
    if (lines.size() < 3) throw model::InputError(file, 1, "", "not a qcar sweep result file");
    auto fields = IdentityFields(lines[0], file);
    Shard shard;
    if (std::string error; !ParseShard(fields["shard"], shard, error)) throw model::InputError(file, 1, "shard", error);
    if (identity.empty()) {
      identity = fields;
      rest = {lines[1], lines[2]};
      shard_count = shard.count;
    } else {
      for (const char* key : {"sha256", "runs"}) {
        if (fields[key] != identity[key]) {
          throw model::InputError(file, 1, key, "differs from " + files[0].name + " ('" + fields[key] + "' vs '" +
                                                    identity[key] + "'): not shards of the same sweep");
        }
      }
      if (shard.count != shard_count) throw model::InputError(file, 1, "shard", "shard count differs from the first file's");
      if (lines[2] != rest[1]) throw model::InputError(file, 3, "", "column header differs from the first file's");
    }
    if (!shards_seen.insert(shard.index).second) {
      throw model::InputError(file, 1, "shard", "shard " + fields["shard"] + " given twice");
    }
    for (std::size_t i = 3; i < lines.size(); ++i) {
      const std::int64_t run = SweepRowIndex(lines[i]);
      if (run < 0) throw model::InputError(file, static_cast<int>(i + 1), "run", "not a result row");
      if (run % shard.count != shard.index) {
        throw model::InputError(file, static_cast<int>(i + 1), "run",
                                "run " + std::to_string(run) + " does not belong to shard " + fields["shard"]);
      }
      auto [it, inserted] = rows.emplace(run, std::make_pair(lines[i] + "\n", file));
      if (!inserted) {
        throw model::InputError(file, static_cast<int>(i + 1), "run",
                                "duplicate: run " + std::to_string(run) + " is also in " + it->second.second);
      }
    }
  }
  if (files.empty()) throw model::InputError(out_name, 0, "", "no shard files to merge");
  std::int64_t total = 0;
  try {
    total = std::stoll(identity["runs"]);
  } catch (const std::exception&) {
    throw model::InputError(files[0].name, 1, "runs", "expected a run count, found '" + identity["runs"] + "'");
  }
  std::vector<std::int64_t> missing;
  for (std::int64_t i = 0; i < total; ++i) {
    if (!rows.count(i)) missing.push_back(i);
  }
  if (!missing.empty()) {
    std::string list;
    for (std::size_t k = 0; k < std::min<std::size_t>(missing.size(), 10); ++k) list += (k ? ", " : "") + std::to_string(missing[k]);
    std::string shards;
    for (std::int64_t s = 0; s < shard_count; ++s) {
      if (!shards_seen.count(s)) shards += (shards.empty() ? "" : ", ") + std::to_string(s) + "/" + std::to_string(shard_count);
    }
    throw model::InputError(out_name, 0, "run",
                            "incomplete: " + std::to_string(missing.size()) + " of " + std::to_string(total) +
                                " runs missing (" + list + (missing.size() > 10 ? ", ..." : "") + ")" +
                                (shards.empty() ? "" : "; shards not given: " + shards));
  }
  std::string output = "# qcar sweep: spec=" + identity["spec"] + " sha256=" + identity["sha256"] +
                       " runs=" + identity["runs"] + " shard=0/1\n" + rest[0] + "\n" + rest[1] + "\n";
  for (const auto& [run, row] : rows) output += row.first;
  return output;
}

}  // namespace qcar::sim
