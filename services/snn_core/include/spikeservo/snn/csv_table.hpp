#pragma once
// Numeric CSV with a fixed header, for the replay CLI's O.csv / Y.csv: every error names the file,
// the line and the column.

#include <Eigen/Core>

#include <filesystem>
#include <span>
#include <stdexcept>
#include <string_view>

namespace spikeservo::snn {

class CsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The first line must name exactly `header` (cells trimmed of blanks); each further line holds one
// finite number per column. Trailing blank lines are ignored. Returns one column per data row
// (header.size() x rows), parsed in double.
Eigen::MatrixXd parse_csv(std::string_view text, std::string_view source, std::span<const std::string_view> header);
Eigen::MatrixXd read_csv(const std::filesystem::path& path, std::span<const std::string_view> header);

}  // namespace spikeservo::snn
