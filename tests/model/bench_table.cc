// Speed of the CSV reader (not run by ctest): build/tests/model/bench_table
// The target (README, Speed): at least 200 MB/s on numeric data, parse and
// convert together, for the two-column records `qcar fit` reads.
//
// The text is generated in memory (two or three columns of %.10g numbers,
// about 25 bytes a row), so the figures are the reader's alone, without
// the disk or the page cache.

#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "model/table.h"

namespace {

std::string NumericCsv(int rows, int columns, bool quoted, char delimiter) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> value(-500, 500);
  std::string text;
  text.reserve(static_cast<std::size_t>(rows) * 13 * static_cast<std::size_t>(columns));
  for (int c = 0; c < columns; ++c) {
    // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on "x" + std::string.
    if (c) text += delimiter;
    if (quoted) text += '"';
    text += 'c';
    text += std::to_string(c);
    text += " [mm]";
    if (quoted) text += '"';
  }
  text += '\n';
  char cell[40];
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      std::snprintf(cell, sizeof cell, quoted ? "\"%.10g\"" : "%.10g", value(rng));
      if (c) text += delimiter;
      text += cell;
    }
    text += '\n';
  }
  return text;
}

// The table takes ownership of its bytes, as ReadTable hands them over; the
// copy for each iteration is not timed.
std::string Copy(benchmark::State& state, const std::string& text) {
  state.PauseTiming();
  std::string copy = text;
  state.ResumeTiming();
  return copy;
}

// Structure pass plus conversion of `selected` columns, as `qcar fit` does.
void BM_ParseAndSelect(benchmark::State& state) {
  const int rows = static_cast<int>(state.range(0));
  const int columns = static_cast<int>(state.range(1));
  const int selected = static_cast<int>(state.range(2));
  const bool quoted = state.range(3) != 0;
  const std::string text = NumericCsv(rows, columns, quoted, ',');
  std::vector<qcar::model::ColumnRequest> requests;
  for (int c = 0; c < selected; ++c) {
    std::string name = "c";
    name += std::to_string(c);
    requests.push_back({name, std::nullopt, std::nullopt});
  }
  for (auto _ : state) {
    const qcar::model::Table table = qcar::model::ParseTable(Copy(state, text), "bench.csv");
    benchmark::DoNotOptimize(qcar::model::SelectColumns(table, requests));
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
  state.counters["rows"] = rows;
}
BENCHMARK(BM_ParseAndSelect)
    ->ArgNames({"rows", "columns", "selected", "quoted"})
    ->Args({1000000, 2, 2, 0})
    ->Args({1000000, 3, 3, 0})
    ->Args({1000000, 6, 2, 0})
    ->Args({1000000, 2, 2, 1})
    ->Unit(benchmark::kMillisecond);

// The structure pass alone (cell counts, quotes, line numbers).
void BM_ParseOnly(benchmark::State& state) {
  const std::string text = NumericCsv(static_cast<int>(state.range(0)), 2, false, ',');
  for (auto _ : state) benchmark::DoNotOptimize(qcar::model::ParseTable(Copy(state, text), "bench.csv"));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
}
BENCHMARK(BM_ParseOnly)->Arg(1000000)->Unit(benchmark::kMillisecond);

// A German export: ';' with decimal commas, converted through the buffer.
void BM_DecimalComma(benchmark::State& state) {
  std::string text = NumericCsv(static_cast<int>(state.range(0)), 2, false, ';');
  for (char& c : text) c = c == '.' ? ',' : c;
  const qcar::model::CsvOptions options{'\0', true};
  for (auto _ : state) {
    const qcar::model::Table table = qcar::model::ParseTable(Copy(state, text), "bench.csv", options);
    benchmark::DoNotOptimize(qcar::model::SelectColumns(table, {{"c0", std::nullopt, std::nullopt},
                                                                {"c1", std::nullopt, std::nullopt}}));
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
}
BENCHMARK(BM_DecimalComma)->Arg(1000000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
