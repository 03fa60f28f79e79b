#pragma once
// The trained policy as a self-contained C99 module for a microcontroller (`spikeservo-snn
// export-c`, docs/onboard.md): NAME.h and NAME.c with the weights as `static const float` arrays,
// the state as one struct, and
//
//   void     NAME_reset(NAME_state*);
//   uint32_t NAME_step(NAME_state*, const float obs[6], float cmd[3]);   // hidden spikes
//
// The module computes what SnnPolicy<float> computes, operation for operation: the observation
// clamp, fc1, LayerNorm, SiLU, fc2, the Norse LIF update, the event-driven readout with
// vmax * tanh and the leaky output stages. Its own expf has the rounding sequence of Eigen's
// vectorised exp, so the hidden layer and every spike are bit-identical to SnnPolicy on x86-64;
// its own tanhf differs from glibc's by a few ulp, which bounds the command difference.
// It needs only <math.h> (sqrtf) and <stdint.h>, and the same C gives bit-identical results on
// the host and on a Cortex-M4F when both are compiled with -ffp-contract=off.

#include "spikeservo/snn/snn_config.hpp"
#include "spikeservo/snn/snn_params.hpp"

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

namespace spikeservo::snn {

inline constexpr std::string_view kDefaultCPrefix = "spikeservo_policy";

// Where a module came from, written into its header comment.
struct CModuleProvenance {
  std::string weights_name;      // the weights file's name (without its directory)
  std::string weights_sha256;    // hex SHA-256 of the weights file's bytes
  std::string exporter_version;  // "spikeservo-snn <project version>"
};

struct CModule {
  std::string prefix;
  std::string header;  // NAME.h
  std::string source;  // NAME.c
};

// A prefix is a C identifier that names the files and prefixes every symbol: [a-z_][a-z0-9_]*, at
// most 40 characters (lower case, so that the upper-case macros never collide with it).
[[nodiscard]] bool valid_c_prefix(std::string_view prefix);

// Renders the module. Deterministic: the same inputs give the same bytes. Throws
// std::invalid_argument for an invalid prefix, parameters that do not fit `model`, or
// non-finite values.
CModule render_c_module(const SnnModelConfig& model, const SnnParams<float>& params, const CModuleProvenance& provenance,
                        std::string_view prefix = kDefaultCPrefix);

// The exporter's version string for provenance ("spikeservo-snn 0.1.0").
std::string c_exporter_version();

// Lower-case hex SHA-256.
std::string sha256_hex(std::span<const std::uint8_t> bytes);

struct CExportResult {
  std::filesystem::path header, source;
  CModuleProvenance provenance;
};

// Reads the weights (load_weights: a gradient or training file, a shape that does not fit the
// model config, a non-finite value or a differing `expected` config throws CheckpointError naming
// the file), renders the module and writes NAME.h and NAME.c into out_dir (created if missing).
// Everything is checked and rendered before anything is written; then both files are written to
// temporaries in out_dir and renamed, so a failure leaves no partial output (and removes out_dir
// if this call created it). Throws std::invalid_argument for a bad prefix, std::runtime_error
// naming the path for I/O failures.
CExportResult export_c_module(const std::filesystem::path& weights, const std::filesystem::path& out_dir,
                              const SnnModelConfig* expected = nullptr, std::string_view prefix = kDefaultCPrefix);

}  // namespace spikeservo::snn
