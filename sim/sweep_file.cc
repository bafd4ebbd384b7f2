#include "sim/sweep_file.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "model/atomic_file.h"
#include "model/error.h"
#include "model/strict_json.h"
#include "model/version.h"

namespace qcar::sim {
namespace {

// The first line of the checkpoint: what its rows belong to. Resume compares
// it (the finished file's sidecar holds the same, for merge).
std::string IdentityLine(const SweepSpec& spec, const Shard& shard) {
  return "# qcar sweep: spec=" + std::filesystem::path(spec.source).filename().string() + " sha256=" + spec.sha256 +
         " runs=" + std::to_string(spec.RunCount()) + " shard=" + std::to_string(shard.index) + "/" +
         std::to_string(shard.count);
}

}  // namespace

std::string SweepHeader(const SweepSpec& spec) {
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

namespace {

// The ERROR cell: the message with no delimiter, quote or line break in it,
// so that the cell needs no quoting (numpy.genfromtxt knows no quotes).
std::string ErrorCell(const std::string& text) {
  std::string cell;
  for (char c : text) cell += c == ',' ? ';' : c == '"' ? '\'' : (c == '\n' || c == '\r') ? ' ' : c;
  return cell;
}

// "deflection [m]" -> {"name": "deflection", "unit": "m"}; no brackets: unit null.
nlohmann::json ColumnJson(const std::string& cell) {
  const std::size_t open = cell.rfind(" [");
  if (open == std::string::npos || cell.back() != ']') return {{"name", cell}, {"unit", nullptr}};
  return {{"name", cell.substr(0, open)}, {"unit", cell.substr(open + 2, cell.size() - open - 3)}};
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
  preamble += SweepHeader(spec);
  return preamble;
}

SweepIdentity IdentityOf(const SweepSpec& spec, const Shard& shard) {
  return {std::filesystem::path(spec.source).filename().string(), spec.sha256, spec.RunCount(), shard};
}

std::string SweepSidecarPath(const std::string& results) { return results + ".json"; }

std::string SweepSidecarText(const SweepIdentity& id, const std::string& results, const std::string& text) {
  const std::vector<std::string> lines = SplitLines(text);
  nlohmann::json columns = nlohmann::json::array();
  if (!lines.empty()) {
    std::stringstream header(lines[0]);
    for (std::string cell; std::getline(header, cell, ',');) columns.push_back(ColumnJson(cell));
  }
  const nlohmann::json sidecar = {
      {"schema", "qcar.sweep_results"},
      {"version", 1},
      {"results", std::filesystem::path(results).filename().string()},
      {"results_sha256", model::Sha256Hex(text)},
      {"rows", lines.empty() ? 0 : static_cast<std::int64_t>(lines.size()) - 1},
      {"spec", id.spec},
      {"spec_sha256", id.spec_sha256},
      {"runs", id.runs},
      {"shard", {{"index", id.shard.index}, {"count", id.shard.count}}},
      {"columns", columns},
      {"units", "SI, in brackets in the header: [1] dimensionless, [-] text"},
      {"status", "ok | diverged | failed; error: the message of a run that did not finish (commas as ';')"},
      {"qcar_version", kVersion}};
  return sidecar.dump(2) + "\n";
}

SweepIdentity ReadSweepSidecar(const std::string& path, const std::string& sidecar_text, const std::string& file,
                               const std::string& text) {
  const nlohmann::json sidecar = model::ParseJsonStrictly(sidecar_text, path);
  const auto field = [&](const char* key) -> const nlohmann::json& {
    if (!sidecar.is_object() || !sidecar.contains(key)) throw model::InputError(path, 0, key, "missing");
    return sidecar.at(key);
  };
  if (field("schema") != "qcar.sweep_results" || field("version") != 1) {
    throw model::InputError(path, 0, "schema", "not a qcar.sweep_results sidecar of version 1");
  }
  if (field("results_sha256") != model::Sha256Hex(text)) {
    throw model::InputError(path, 0, "results_sha256",
                            "does not match " + file + ": the results file changed after qcar wrote it, or the sidecar "
                                "belongs to another run; run the shard again");
  }
  // Each value names its own field when it has the wrong type.
  const auto read = [&]<typename T>(const nlohmann::json& value, const std::string& name, T* target) {
    try {
      *target = value.get<T>();
    } catch (...) {
      model::RethrowAsInputError(path, name);
    }
  };
  SweepIdentity id;
  read(field("spec"), "spec", &id.spec);
  read(field("spec_sha256"), "spec_sha256", &id.spec_sha256);
  read(field("runs"), "runs", &id.runs);
  const nlohmann::json& shard = field("shard");
  if (!shard.is_object() || !shard.contains("index") || !shard.contains("count")) {
    throw model::InputError(path, 0, "shard", "expected {\"index\": I, \"count\": N}");
  }
  read(shard["index"], "shard.index", &id.shard.index);
  read(shard["count"], "shard.count", &id.shard.count);
  if (id.runs < 0) throw model::InputError(path, 0, "runs", "negative run count");
  if (id.shard.count < 1 || id.shard.index < 0 || id.shard.index >= id.shard.count) {
    throw model::InputError(path, 0, "shard", "not a shard i/N with 0 <= i < N");
  }
  return id;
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
  if (!result.ok) row += ErrorCell(result.error);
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

MergedSweep MergeSweepShards(const std::vector<SweepFile>& files, const std::string& out_name) {
  if (files.empty()) throw model::InputError(out_name, 0, "", "no shard files to merge");
  std::optional<SweepIdentity> identity;
  std::string header;
  std::map<std::int64_t, std::pair<std::string, std::string>> rows;  // run -> (row, file)
  std::set<std::int64_t> shards_seen;
  const std::string first = SweepSidecarPath(files[0].name);
  for (const SweepFile& input : files) {
    const std::string& file = input.name;
    const std::string& text = input.text;
    std::size_t complete = 0;
    const std::vector<std::string> lines = SplitLines(text, &complete);
    if (complete != text.size()) throw model::InputError(file, static_cast<int>(lines.size() + 1), "", "torn last line");
    if (lines.empty() || lines[0].rfind("run,", 0) != 0) {
      throw model::InputError(file, 1, "", "not a qcar sweep result file: it does not start with its header 'run,...'");
    }
    const std::string sidecar = SweepSidecarPath(file);
    if (!input.sidecar) {
      throw model::InputError(sidecar, 0, "",
                              "missing: the sidecar that qcar sweep writes beside " + file +
                                  " (its spec, hash and shard) is needed to merge it");
    }
    const SweepIdentity shard = ReadSweepSidecar(sidecar, *input.sidecar, file, text);
    const std::string shard_text = std::to_string(shard.shard.index) + "/" + std::to_string(shard.shard.count);
    if (!identity) {
      identity = shard;
      header = lines[0];
    } else {
      if (shard.spec_sha256 != identity->spec_sha256 || shard.runs != identity->runs) {
        throw model::InputError(sidecar, 0, shard.spec_sha256 != identity->spec_sha256 ? "spec_sha256" : "runs",
                                "differs from " + first + ": not shards of the same sweep");
      }
      if (shard.shard.count != identity->shard.count) {
        throw model::InputError(sidecar, 0, "shard", "shard count differs from " + first + "'s");
      }
      if (lines[0] != header) throw model::InputError(file, 1, "", "column header differs from the first file's");
    }
    if (!shards_seen.insert(shard.shard.index).second) {
      throw model::InputError(file, 0, "shard", "shard " + shard_text + " given twice");
    }
    for (std::size_t i = 1; i < lines.size(); ++i) {
      const std::int64_t run = SweepRowIndex(lines[i]);
      if (run < 0) throw model::InputError(file, static_cast<int>(i + 1), "run", "not a result row");
      if (run % shard.shard.count != shard.shard.index) {
        throw model::InputError(file, static_cast<int>(i + 1), "run",
                                "run " + std::to_string(run) + " does not belong to shard " + shard_text);
      }
      auto [it, inserted] = rows.emplace(run, std::make_pair(lines[i] + "\n", file));
      if (!inserted) {
        throw model::InputError(file, static_cast<int>(i + 1), "run",
                                "duplicate: run " + std::to_string(run) + " is also in " + it->second.second);
      }
    }
  }
  const std::int64_t total = identity->runs;
  std::vector<std::int64_t> missing;
  for (std::int64_t i = 0; i < total && missing.size() <= 10; ++i) {
    if (!rows.count(i)) missing.push_back(i);
  }
  if (!missing.empty() || static_cast<std::int64_t>(rows.size()) != total) {
    const std::int64_t missing_count = total - static_cast<std::int64_t>(rows.size());
    std::string list;
    for (std::size_t k = 0; k < std::min<std::size_t>(missing.size(), 10); ++k) list += (k ? ", " : "") + std::to_string(missing[k]);
    std::string shards;
    for (std::int64_t s = 0; s < identity->shard.count; ++s) {
      if (!shards_seen.count(s)) {
        shards += (shards.empty() ? "" : ", ") + std::to_string(s) + "/" + std::to_string(identity->shard.count);
      }
    }
    throw model::InputError(out_name, 0, "run",
                            "incomplete: " + std::to_string(missing_count) + " of " + std::to_string(total) +
                                " runs missing (" + list + (missing_count > 10 ? ", ..." : "") + ")" +
                                (shards.empty() ? "" : "; shards not given: " + shards));
  }
  MergedSweep merged{header + "\n", *identity};
  merged.identity.shard = Shard{};
  for (const auto& [run, row] : rows) merged.text += row.first;
  return merged;
}

}  // namespace qcar::sim
