#include "spikeservo/snn_learner/progress_line.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace spikeservo::learner {

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<long long>(std::lround(seconds));
  if (s < 60) return fmt::format("{}s", s);
  if (s < 3600) return fmt::format("{}m{:02d}s", s / 60, s % 60);
  return fmt::format("{}h{:02d}m", s / 3600, (s % 3600) / 60);
}

std::string format_eta(const Progress& p) {
  return p.steps_done > 0 ? format_duration(p.elapsed_s * p.steps_left / p.steps_done) : "?";
}

std::string format_progress(const Progress& p, const std::string& extra, std::size_t width) {
  constexpr int kBar = 20;
  const double f = p.total > 0 ? std::clamp(static_cast<double>(p.done) / p.total, 0.0, 1.0) : 0.0;
  const int filled = static_cast<int>(std::floor(f * kBar));
  const std::string eta = format_eta(p);
  std::string line = fmt::format("[{}{}] {:>5}/{} {:3.0f}%  {} elapsed  ETA {}", std::string(filled, '#'),
                                 std::string(kBar - filled, '.'), p.done, p.total, 100.0 * f,
                                 format_duration(p.elapsed_s), eta);
  if (!extra.empty()) line += "  " + extra;
  if (line.size() > width) line.resize(width);
  return line;
}

}  // namespace spikeservo::learner
