#pragma once
// The rows of a sweep result file (tools/cmd_sweep.cc writes them):
//   RUN,VALUE...,METRIC...,STATUS,ERROR
// where ERROR is empty or one double-quoted field ("" for a quote inside).

#include <cstdint>
#include <string>
#include <vector>

namespace qcar::tools {

// The run index of a row ("17,0.5,..." -> 17), or -1 when it has none.
inline std::int64_t RowIndex(const std::string& line) {
  const std::size_t comma = line.find(',');
  if (comma == 0 || comma == std::string::npos || comma > 18) return -1;
  std::int64_t n = 0;
  for (std::size_t i = 0; i < comma; ++i) {
    if (line[i] < '0' || line[i] > '9') return -1;
    n = n * 10 + (line[i] - '0');
  }
  return n;
}

// The STATUS cell of a row (ok, diverged, failed), or "" when malformed.
inline std::string RowStatus(const std::string& line) {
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

// Splits text into lines (without '\n'); a last line without '\n' is torn.
inline std::vector<std::string> SplitLines(const std::string& text, std::size_t* complete_bytes = nullptr) {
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

}  // namespace qcar::tools
