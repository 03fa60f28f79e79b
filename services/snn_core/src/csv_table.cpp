#include "spikeservo/snn/csv_table.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace spikeservo::snn {

namespace {

std::string_view trim(std::string_view s) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return cells;
}

}  // namespace

Eigen::MatrixXd parse_csv(std::string_view text, std::string_view source, std::span<const std::string_view> header) {
  const std::string expected = fmt::format("{}", fmt::join(header, ","));
  std::vector<std::string_view> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    const auto nl = text.find('\n', start);
    lines.push_back(text.substr(start, nl == std::string_view::npos ? std::string_view::npos : nl - start));
    if (nl == std::string_view::npos) break;
    start = nl + 1;
  }
  while (!lines.empty() && trim(lines.back()).empty()) lines.pop_back();
  if (lines.empty()) throw CsvError(fmt::format("{}: empty file (expected the header '{}')", source, expected));

  const auto names = split(lines.front());
  bool header_ok = names.size() == header.size();
  for (std::size_t c = 0; header_ok && c < names.size(); ++c) header_ok = names[c] == header[c];
  if (!header_ok) {
    throw CsvError(fmt::format("{}:1: header is '{}', expected '{}'", source, trim(lines.front()), expected));
  }
  if (lines.size() == 1) throw CsvError(fmt::format("{}: no data rows after the header", source));

  const auto cols = static_cast<Eigen::Index>(header.size());
  Eigen::MatrixXd out(cols, static_cast<Eigen::Index>(lines.size() - 1));
  for (std::size_t l = 1; l < lines.size(); ++l) {
    const std::size_t line_no = l + 1;
    if (trim(lines[l]).empty()) throw CsvError(fmt::format("{}:{}: empty row", source, line_no));
    const auto cells = split(lines[l]);
    if (cells.size() != header.size()) {
      throw CsvError(fmt::format("{}:{}: {} columns, expected {} ({})", source, line_no, cells.size(), header.size(), expected));
    }
    for (std::size_t c = 0; c < cells.size(); ++c) {
      std::string_view cell = cells[c];
      if (cell.size() > 1 && cell.front() == '+') cell.remove_prefix(1);
      double v = 0.0;
      const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
      if (cell.empty() || ec != std::errc() || ptr != cell.data() + cell.size()) {
        throw CsvError(fmt::format("{}:{}: column '{}' is not a number ('{}')", source, line_no, header[c], cells[c]));
      }
      if (!std::isfinite(v)) {
        throw CsvError(fmt::format("{}:{}: column '{}' is not finite ('{}')", source, line_no, header[c], cells[c]));
      }
      out(static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(l - 1)) = v;
    }
  }
  return out;
}

Eigen::MatrixXd read_csv(const std::filesystem::path& path, std::span<const std::string_view> header) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw CsvError(fmt::format("{}: no such file", path.string()));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CsvError(fmt::format("{}: cannot open", path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_csv(ss.str(), path.string(), header);
}

}  // namespace spikeservo::snn
