#include "spikeservo/evaluator/evaluation.hpp"

#include "spikeservo/common/config.hpp"
#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <regex>
#include <stdexcept>

namespace spikeservo::evaluator {
namespace {

void write_csv(const std::filesystem::path& path, const EvalRun& r) {
  std::ofstream f(path);
  f << "step,t_s,px,py,pz,vx,vy,vz,active,watchdog,expert_vx,expert_vy,expert_vz,snn_vx,snn_vy,snn_vz,q,dx,dy,s,gx,gy,"
       "visible,rate,spikes\n";
  const auto vec = [&](const std::optional<Eigen::Vector3d>& v) {
    return v ? fmt::format("{},{},{}", v->x(), v->y(), v->z()) : std::string(",,");
  };
  for (const auto& s : r.steps) {
    f << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},", s.step, s.t_s, s.p_W.x(), s.p_W.y(), s.p_W.z(), s.v_W.x(),
                     s.v_W.y(), s.v_W.z(), to_string(s.active), s.watchdog ? 1 : 0, vec(s.expert_v_W), vec(s.snn_v_W));
    if (s.o) {
      f << fmt::format("{},{},{},{},{},{},", (*s.o)[0], (*s.o)[1], (*s.o)[2], (*s.o)[3], (*s.o)[4], (*s.o)[5]);
    } else {
      f << ",,,,,,";
    }
    f << (s.visible ? 1 : 0) << "," << (s.rate ? fmt::format("{}", *s.rate) : "") << "," << s.spikes << "\n";
  }
}

// Written after the run: encoding PNGs while it flies would delay reading the lockstep topics.
void save_frames(const std::filesystem::path& out, const EvalRun& run, const EvalFrames& frames) {
  if (frames.empty()) return;
  const auto dir = out / "frames";
  std::filesystem::create_directories(dir);
  for (const auto& [step, image] : frames) {
    const auto path = dir / fmt::format("pose{:03d}_{}_step{:04d}.png", run.pose_index, to_string(run.controller), step);
    if (!cv::imwrite(path.string(), image)) spdlog::warn("cannot write {}", path.string());
  }
}

// What an earlier evaluation (and `spikeservo report`) wrote into `out`, and nothing else: a
// summary or report left beside runs that stop half-way would describe other runs, while a
// directory the user keeps other files in must not be emptied.
void remove_earlier_results(const std::filesystem::path& out) {
  static const std::regex run_csv(R"(pose\d{3}_(expert|snn)\.csv)"), frame_png(R"(pose\d{3}_(expert|snn)_step\d{4}\.png)"),
      figure_png(R"((fig\d_[a-z_]+|training_curves)\.png)");
  const auto remove_matching = [](const std::filesystem::path& dir, const std::regex& name) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) return;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.is_regular_file() && std::regex_match(e.path().filename().string(), name)) std::filesystem::remove(e.path());
    }
  };
  remove_matching(out / "runs", run_csv);
  remove_matching(out / "frames", frame_png);
  remove_matching(out / "figures", figure_png);
  for (const char* file : {"summary.json", "summary.md", "report.html"}) std::filesystem::remove(out / file);
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  snn::write_file_atomic(path, {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()});
}

}  // namespace

EvalConfig eval_config_for(const snn::SnnModelConfig& model) {
  EvalConfig cfg;
  cfg.network.proj_hidden = model.proj_hidden;
  cfg.network.neurons = model.neurons;
  cfg.network.internal_steps = model.internal_steps;
  cfg.network.leaky_stages = model.output_decay > 0.0 ? model.output_stages : 0;
  return cfg;
}

SnnWeightsUpdate evaluation_weights(const std::filesystem::path& file, const snn::SnnModelConfig& model) {
  std::vector<std::uint8_t> blob;
  try {
    blob = snn::read_file_bytes(file);
    (void)snn::decode_weights(blob, file.string(), &model);
  } catch (const std::exception& e) {
    throw config::ConfigError(fmt::format("--weights: {}", e.what()));
  }
  const std::uint32_t crc = snn::crc32_of(blob);
  const std::uint32_t version = 0x40000000U | (crc & 0x3FFFFFFFU);
  return snn::make_weights_packet(std::move(blob), version, 0, "evaluate " + file.filename().string());
}

int evaluate(const EvaluateOptions& o, const TaskConfig& task, const EvalConfig& cfg, std::uint32_t weights_version,
             EvalFleet& fleet) {
  if (fleet.size() == 0 || o.poses == 0) throw std::invalid_argument("evaluate: needs a worker and a pose");
  const std::vector<EvalJob> jobs = evaluation_jobs(o.poses, o.seed, task);
  remove_earlier_results(o.out);
  std::filesystem::create_directories(o.out / "runs");
  std::vector<std::optional<EvalRun>> runs(jobs.size());
  std::vector<RunMetrics> metrics(jobs.size());
  std::vector<bool> busy(fleet.size(), false);
  std::size_t next = 0, in_flight = 0, recorded = 0;
  std::uint32_t printed = 0;  // poses whose line is out
  const auto stopped = [&](const std::string& why, const std::string& advice) {
    const std::string kept = recorded == 0 ? std::string("no run was recorded")
                                           : fmt::format("the {} runs recorded are in {}", recorded, (o.out / "runs").string());
    std::fprintf(stderr, "spikeservo: %s; %s and no summary was written%s\n", why.c_str(), kept.c_str(), advice.c_str());
    return 3;
  };
  for (;;) {
    for (std::uint32_t w = 0; w < fleet.size() && next < jobs.size(); ++w) {
      if (busy[w]) continue;
      fleet.fly(w, next, jobs[next]);
      busy[w] = true;
      ++next;
      ++in_flight;
    }
    if (in_flight == 0) break;
    auto flown = fleet.next();
    if (!flown) return stopped(fmt::format("evaluation interrupted at pose {} of {}", printed + 1, o.poses), "");
    busy[flown->worker] = false;
    --in_flight;
    const EvalJob& job = jobs[flown->job];
    if (!flown->run) {
      return stopped(fmt::format("evaluation stopped at pose {} of {} (the {} run could not be recorded, see above)",
                                 job.pose_index + 1, o.poses, to_string(job.controller)),
                     ". Check the services (spikeservo status) and run the evaluation again: its runs are deterministic");
    }
    EvalRun& run = *flown->run;
    if (job.controller == CommandSource::Snn) {
      for (const auto& s : run.steps) {
        if (s.weights_version != weights_version) {
          throw std::runtime_error(fmt::format("snn_inference flew weights version {} at step {}, not the evaluated {}",
                                               s.weights_version, s.step, weights_version));
        }
      }
    }
    save_frames(o.out, run, flown->frames);
    write_csv(o.out / "runs" / fmt::format("pose{:03d}_{}.csv", job.pose_index, to_string(job.controller)), run);
    metrics[flown->job] = compute_metrics(run, task.target_W, cfg);
    runs[flown->job] = std::move(run);
    ++recorded;
    while (printed < o.poses && runs[2 * printed] && runs[2 * printed + 1]) {
      const EvalJob& first = jobs[2 * printed];
      std::string line = fmt::format("pose {}/{} from [{:.2f}, {:.2f}, {:.2f}] m:", printed + 1, o.poses,
                                     first.pose.p_W.x(), first.pose.p_W.y(), first.pose.p_W.z());
      for (std::size_t j = 2 * printed; j < 2 * printed + 2; ++j) {
        line += fmt::format("  {} {} {:.1f} cm", to_string(jobs[j].controller), metrics[j].outcome,
                            100 * metrics[j].final_error_m);
      }
      std::fprintf(stderr, "%s\n", line.c_str());
      ++printed;
    }
  }
  std::vector<EvalRun> all;
  all.reserve(runs.size());
  for (auto& r : runs) all.push_back(std::move(*r));
  nlohmann::json summary = summary_json(all, metrics, cfg);
  summary["weights"] = o.weights.string();
  summary["weights_version"] = weights_version;
  summary["seed"] = o.seed;
  summary["steps"] = o.steps;
  summary["target"] = {task.target_W.x(), task.target_W.y(), task.target_W.z()};
  const std::string md = summary_markdown(summary);
  write_text(o.out / "summary.json", summary.dump(2) + "\n");
  write_text(o.out / "summary.md", fmt::format("# Evaluation: {} poses x {} steps, seed {}\n\nweights: `{}`\n\n{}", o.poses,
                                               o.steps, o.seed, o.weights.string(), md));
  std::cout << md << std::flush;
  return 0;
}

}  // namespace spikeservo::evaluator
