// spikeservo-snn: runs the SNN policy outside the services, so anyone can check it against
// another implementation (docs/snn.md).
//
//   spikeservo-snn replay --weights W.safetensors --obs O.csv [--targets Y.csv]
//                         [--grad-out G.safetensors] [--out R.csv] [--config C.yaml]
//   spikeservo-snn init --seed S --out W.safetensors [--config C.yaml]   (default model: snn_inference's)
//   spikeservo-snn export-c --weights W.safetensors --out DIR [--config C.yaml] [--prefix NAME]
//
// Exit codes: 0 success, 1 bad input (missing or malformed file), 2 bad usage or config.

#include "spikeservo/common/paths.hpp"
#include "spikeservo/snn/c_export.hpp"
#include "spikeservo/snn/csv_table.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_config.hpp"
#include "spikeservo/snn_inference/snn_inference_config.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <array>
#include <cstdio>
#include <optional>
#include <string>

namespace spikeservo::snn {
namespace {

constexpr int kExitInput = 1;
constexpr int kExitUsage = 2;

constexpr std::array<std::string_view, 6> kObsHeader{"q", "dx", "dy", "s", "gx", "gy"};
constexpr std::array<std::string_view, 3> kTargetHeader{"vx", "vy", "vz"};

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct ReplayArgs {
  std::string weights, obs, targets, grad_out, out, config;
};

struct InitArgs {
  std::uint64_t seed = 0;
  std::string out, config;
};

struct ExportCArgs {
  std::string weights, out, config, prefix = std::string(kDefaultCPrefix);
};

SnnConfig load_config(const std::string& path) {
  return path.empty() ? SnnConfig{} : config::load_file<SnnConfig>(path);
}

std::span<const std::uint8_t> as_bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

int replay(const ReplayArgs& a) {
  if (!a.grad_out.empty() && a.targets.empty()) throw UsageError("--grad-out needs --targets (the gradient is of the loss)");
  const SnnConfig cfg = load_config(a.config);
  const SnnWeights w = load_weights(a.weights, a.config.empty() ? nullptr : &cfg.model);
  const Eigen::MatrixXd obs = read_csv(a.obs, kObsHeader);
  std::optional<Eigen::MatrixXd> targets;
  if (!a.targets.empty()) {
    targets = read_csv(a.targets, kTargetHeader);
    if (targets->cols() != obs.cols()) {
      throw CsvError(fmt::format("{} has {} rows but {} has {}: one expert command per observation", a.targets,
                                 targets->cols(), a.obs, obs.cols()));
    }
  }

  SnnBptt<float> engine(w.model, cfg.training);
  // The observations are parsed in double and rounded to float, as numpy + torch.tensor(...).float() would.
  const SnnBptt<float>::ObsSeq obs_f = obs.cast<float>();
  engine.forward(w.params, obs_f);

  const int per_step = w.model.neurons * w.model.internal_steps;
  std::string csv = "step,spikes,rate,vx,vy,vz\n";
  const auto cmd = engine.commands();
  for (Eigen::Index t = 0; t < engine.steps(); ++t) {
    const std::uint32_t spikes = engine.spikes(t);
    const float rate = static_cast<float>(spikes) / static_cast<float>(per_step);
    csv += fmt::format("{},{},{},{},{},{}\n", t, spikes, rate, cmd(0, t), cmd(1, t), cmd(2, t));
  }
  if (a.out.empty()) {
    std::fwrite(csv.data(), 1, csv.size(), stdout);
  } else {
    write_file_atomic(a.out, as_bytes(csv));
  }

  if (targets) {
    const SnnBptt<float>::CmdSeq y = targets->cast<float>();
    SnnLoss<float> loss;
    if (a.grad_out.empty()) {
      loss = engine.loss(y);
    } else {
      SnnParams<float> grad;
      loss = engine.backward(y, grad);
      write_file_atomic(a.grad_out, encode_gradient(w.model, grad, loss));
    }
    std::fprintf(stderr, "%s\n",
                 fmt::format(R"({{"loss.total":{},"loss.bc":{},"loss.jerk":{},"loss.rate":{},"rbar":{},"steps":{},"warmup_steps":{}}})",
                             loss.total, loss.bc, loss.jerk, loss.rate, loss.rbar, loss.steps, loss.warmup_steps)
                     .c_str());
  }
  return 0;
}

int init(const InitArgs& a) {
  // Without --config: the model snn_inference runs (its config file), so the weights fly there.
  const SnnModelConfig model =
      a.config.empty()
          ? config::load_file<snn_inference::SnnInferenceConfig>(spikeservo::config_dir() / "snn_inference.yaml").model
          : load_config(a.config).model;
  save_weights(a.out, model, SnnParams<float>::pytorch_default(model, a.seed));
  return 0;
}

int export_c(const ExportCArgs& a) {
  if (!valid_c_prefix(a.prefix)) {
    throw UsageError(fmt::format("--prefix '{}' is not a valid C name: use [a-z_][a-z0-9_]*, at most 40 characters", a.prefix));
  }
  const SnnConfig cfg = load_config(a.config);
  const CExportResult r = export_c_module(a.weights, a.out, a.config.empty() ? nullptr : &cfg.model, a.prefix);
  std::fprintf(stderr, "spikeservo-snn: wrote %s and %s (weights sha256 %s)\n", r.header.string().c_str(),
               r.source.string().c_str(), r.provenance.weights_sha256.c_str());
  return 0;
}

int run(int argc, char** argv) {
  CLI::App app{"spikeservo-snn: run the rate-decoded LIF policy on recorded observations (docs/snn.md)"};
  app.require_subcommand(1);

  ReplayArgs r;
  CLI::App* rep = app.add_subcommand("replay", "run the policy from a fresh state over O.csv as one episode");
  rep->add_option("--weights", r.weights, "weights (safetensors)")->required();
  rep->add_option("--obs", r.obs, "observations, header q,dx,dy,s,gx,gy, one row per control step")->required();
  rep->add_option("--targets", r.targets, "expert commands, header vx,vy,vz: compute the episode loss");
  rep->add_option("--grad-out", r.grad_out, "write the gradient of the total loss per parameter (needs --targets)");
  rep->add_option("--out", r.out, "per-step output step,spikes,rate,vx,vy,vz (default: stdout)");
  rep->add_option("--config", r.config, "SNN config YAML (model, training); default: the weights' own model config");

  InitArgs i;
  CLI::App* ini = app.add_subcommand("init", "write seeded PyTorch-default initial weights");
  ini->add_option("--seed", i.seed, "random seed")->required();
  ini->add_option("--out", i.out, "output weights (safetensors)")->required();
  ini->add_option("--config", i.config,
                  "SNN config YAML (its model section); default: snn_inference's model (deploy/config/snn_inference.yaml)");

  ExportCArgs x;
  CLI::App* xc = app.add_subcommand("export-c", "write the policy as a self-contained C99 module NAME.h + NAME.c (docs/onboard.md)");
  xc->add_option("--weights", x.weights, "weights (safetensors)")->required();
  xc->add_option("--out", x.out, "directory for NAME.h and NAME.c (created if missing)")->required();
  xc->add_option("--config", x.config, "SNN config YAML: the weights' model config must equal its model section");
  xc->add_option("--prefix", x.prefix, "NAME: file names and symbol prefix (default spikeservo_policy)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitUsage;
  }
  try {
    if (rep->parsed()) return replay(r);
    if (xc->parsed()) return export_c(x);
    return init(i);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "spikeservo-snn: %s\n", e.what());
    return kExitUsage;
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "spikeservo-snn: config error: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "spikeservo-snn: %s\n", e.what());
    return kExitInput;
  }
}

}  // namespace
}  // namespace spikeservo::snn

int main(int argc, char** argv) { return spikeservo::snn::run(argc, argv); }
