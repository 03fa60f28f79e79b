#pragma once
// The learner's terminal progress: one line, rewritten in place on a terminal. The ETA is
// weighted by control steps, since the curriculum makes late episodes longer than early ones.

#include <cstdint>
#include <string>

namespace spikeservo::learner {

struct Progress {
  std::uint32_t done = 0;   // episodes handled
  std::uint32_t total = 0;
  double steps_done = 0;    // control steps of the episodes handled in this process
  double steps_left = 0;    // of the episodes still to run
  double elapsed_s = 0;     // in this process
};

// "[#######.............]  351/1000  35%  2m10s elapsed  ETA 6m02s  <extra>", at most `width`
// characters.
std::string format_progress(const Progress& p, const std::string& extra, std::size_t width = 100);
// "6m02s" from the step-weighted rate so far; "?" before any step is done.
std::string format_eta(const Progress& p);
// "6m02s", "1h04m", "12s".
std::string format_duration(double seconds);

}  // namespace spikeservo::learner
