#include "spikeservo/snn/c_export.hpp"

#include "c_module_template.hpp"
#include "spikeservo/common/config.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/snn/lif.hpp"
#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"

#include <fmt/format.h>
#include <openssl/evp.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <map>
#include <stdexcept>
#include <vector>

#ifndef SPIKESERVO_VERSION
#error "SPIKESERVO_VERSION must be defined by the build (the project version)"
#endif

namespace spikeservo::snn {

namespace {

namespace fs = std::filesystem;

constexpr std::size_t kMaxPrefixLength = 40;
constexpr int kValuesPerLine = 6;

// A float as a C literal that reads back as exactly this float: fmt's shortest round-trip text
// (C compilers round a decimal constant with an f suffix correctly) plus ".0" where it has no
// point or exponent.
std::string c_float(float v) {
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s + "f";
}

template <class Get>
std::string c_values(int count, Get&& get, std::string_view indent) {
  std::string out;
  for (int k = 0; k < count; ++k) {
    if (k % kValuesPerLine == 0) out += fmt::format("\n{}", indent);
    out += c_float(get(k));
    if (k + 1 < count) out += k % kValuesPerLine == kValuesPerLine - 1 ? "," : ", ";
  }
  return out;
}

std::string c_vector(std::string_view name, int count, const auto& get) {
  return fmt::format("static const float {}[{}] = {{{}\n}};\n", name, count, c_values(count, get, "  "));
}

// rows x cols, row r = get(r, 0 .. cols - 1).
std::string c_matrix(std::string_view name, int rows, int cols, const auto& get) {
  std::string out = fmt::format("static const float {}[{}][{}] = {{\n", name, rows, cols);
  for (int r = 0; r < rows; ++r) {
    const auto row = [&](int c) { return get(r, c); };
    out += cols <= kValuesPerLine ? "  {" + c_values(cols, row, "").substr(1) + "}"
                                  : "  {" + c_values(cols, row, "    ") + "\n  }";
    out += r + 1 < rows ? ",\n" : "\n";
  }
  return out + "};\n";
}

std::string c_initialiser(std::span<const float> v) {
  std::string out = "{";
  for (std::size_t k = 0; k < v.size(); ++k) out += (k > 0 ? ", " : "") + c_float(v[k]);
  return out + "}";
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// The model config as the comment lines of the header, in the config's own key order.
std::string model_yaml_comment(const SnnModelConfig& model) {
  YAML::Emitter e;
  e << written_model(model);  // as the weights file's metadata writes it
  std::string out;
  std::string_view text = e.c_str();
  while (!text.empty()) {
    const auto nl = text.find('\n');
    out += fmt::format(" *     {}\n", text.substr(0, nl));
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
  }
  if (!out.empty()) out.pop_back();  // the template's line break follows
  return out;
}

// {{key}} -> vars[key]; {{#flag}}..{{/flag}} kept when flags[flag], {{^flag}}..{{/flag}} when not.
// A section tag alone on its line takes the line with it. An unknown key or flag is a bug in the
// template: std::logic_error.
std::string render(std::string_view tmpl, const std::map<std::string, std::string>& vars,
                   const std::map<std::string, bool>& flags) {
  std::string out;
  std::vector<bool> keep{true};
  std::size_t pos = 0;
  while (pos < tmpl.size()) {
    const auto open = tmpl.find("{{", pos);
    const auto text = tmpl.substr(pos, open == std::string_view::npos ? std::string_view::npos : open - pos);
    if (keep.back()) out += text;
    if (open == std::string_view::npos) break;
    const auto close = tmpl.find("}}", open);
    if (close == std::string_view::npos) throw std::logic_error("C template: unclosed {{");
    const std::string tag(tmpl.substr(open + 2, close - open - 2));
    pos = close + 2;
    if (tag.empty()) throw std::logic_error("C template: empty tag");
    const char kind = tag[0];
    if (kind == '#' || kind == '^' || kind == '/') {
      const auto line_start = tmpl.rfind('\n', open);
      const auto before = tmpl.substr(line_start == std::string_view::npos ? 0 : line_start + 1,
                                      open - (line_start == std::string_view::npos ? 0 : line_start + 1));
      const bool standalone = before.find_first_not_of(' ') == std::string_view::npos &&
                              (pos == tmpl.size() || tmpl[pos] == '\n');
      if (standalone) {
        if (keep.back()) out.resize(out.size() - before.size());
        if (pos < tmpl.size()) ++pos;
      }
      if (kind == '/') {
        if (keep.size() < 2) throw std::logic_error("C template: unmatched {{/" + tag.substr(1) + "}}");
        keep.pop_back();
        continue;
      }
      const auto f = flags.find(tag.substr(1));
      if (f == flags.end()) throw std::logic_error("C template: unknown flag " + tag.substr(1));
      keep.push_back(keep.back() && (f->second == (kind == '#')));
      continue;
    }
    const auto v = vars.find(tag);
    if (v == vars.end()) throw std::logic_error("C template: unknown key " + tag);
    if (keep.back()) out += v->second;
  }
  if (keep.size() != 1) throw std::logic_error("C template: unclosed section");
  return out;
}

std::string weight_arrays(std::string_view prefix, const SnnParams<float>& p) {
  const auto name = [&](std::string_view what) { return fmt::format("{}_{}", prefix, what); };
  const auto vec = [](const auto& v) { return [&v](int k) { return v(k); }; };
  std::string out;
  out += c_matrix(name("fc1_weight"), static_cast<int>(p.fc1_weight.rows()), static_cast<int>(p.fc1_weight.cols()),
                  [&](int r, int c) { return p.fc1_weight(r, c); });
  out += c_vector(name("fc1_bias"), static_cast<int>(p.fc1_bias.size()), vec(p.fc1_bias));
  out += c_vector(name("ln_weight"), static_cast<int>(p.ln_weight.size()), vec(p.ln_weight));
  out += c_vector(name("ln_bias"), static_cast<int>(p.ln_bias.size()), vec(p.ln_bias));
  out += c_matrix(name("fc2_weight"), static_cast<int>(p.fc2_weight.rows()), static_cast<int>(p.fc2_weight.cols()),
                  [&](int r, int c) { return p.fc2_weight(r, c); });
  out += c_vector(name("fc2_bias"), static_cast<int>(p.fc2_bias.size()), vec(p.fc2_bias));
  // Transposed: the event-driven readout adds one neuron's three weights at a time.
  out += c_matrix(name("readout_weight"), static_cast<int>(p.readout_weight.cols()), kCmdDim,
                  [&](int n, int j) { return p.readout_weight(j, n); });
  out += c_vector(name("readout_bias"), kCmdDim, vec(p.readout_bias));
  return out;
}

}  // namespace

bool valid_c_prefix(std::string_view prefix) {
  if (prefix.empty() || prefix.size() > kMaxPrefixLength) return false;
  if (std::isdigit(static_cast<unsigned char>(prefix[0])) != 0) return false;
  for (const char c : prefix) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

std::string c_exporter_version() { return fmt::format("spikeservo-snn {}", SPIKESERVO_VERSION); }

std::string sha256_hex(std::span<const std::uint8_t> bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &size, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("SHA-256 failed (OpenSSL EVP_Digest)");
  }
  std::string out;
  for (unsigned int k = 0; k < size; ++k) out += fmt::format("{:02x}", digest[k]);
  return out;
}

CModule render_c_module(const SnnModelConfig& model, const SnnParams<float>& params, const CModuleProvenance& provenance,
                        std::string_view prefix) {
  if (!valid_c_prefix(prefix)) {
    throw std::invalid_argument(fmt::format(
        "prefix '{}' is not a valid C name for the module: use [a-z_][a-z0-9_]*, at most {} characters", prefix,
        kMaxPrefixLength));
  }
  model.validate(config::Checker("model"));
  if (!params.matches(model)) throw std::invalid_argument("SNN parameters do not have the shapes the model config gives");
  if (!params.all_finite()) throw std::invalid_argument("SNN parameters hold a non-finite value");

  // The constants as SnnModel forms them (LifConstants::from, the casts in SnnModel's constructor).
  const LifConstants<float> lif = LifConstants<float>::from(model);
  const auto decay = static_cast<float>(model.output_decay);
  const bool leaky = decay != 0.0F;
  const Eigen::Vector3f v_max = model.v_max_mps.cast<float>();
  const Eigen::Vector3f command_limit = model.command_limit_mps.cast<float>();
  const bool limited = (command_limit.array() > 0.0F).any();

  const std::map<std::string, bool> flags{{"leaky", leaky}, {"limited", limited}, {"primed", model.prime_steps > 0}};
  std::map<std::string, std::string> vars{
      {"prefix", std::string(prefix)},
      {"PREFIX", upper(prefix)},
      {"weights_name", provenance.weights_name},
      {"weights_sha256", provenance.weights_sha256},
      {"exporter_version", provenance.exporter_version},
      {"model_yaml", model_yaml_comment(model)},
      {"proj_hidden", std::to_string(model.proj_hidden)},
      {"neurons", std::to_string(model.neurons)},
      {"internal_steps", std::to_string(model.internal_steps)},
      {"output_stages", std::to_string(leaky ? model.output_stages : 0)},
      {"prime_steps", std::to_string(model.prime_steps)},
      {"weights", weight_arrays(prefix, params)},
      {"lif_a", c_float(lif.a)},
      {"lif_neg_b", c_float(lif.neg_b)},
      {"v_th", c_float(lif.v_th)},
      {"v_leak", c_float(lif.v_leak)},
      {"v_reset", c_float(lif.v_reset)},
      {"layer_norm_eps", c_float(static_cast<float>(model.layer_norm_eps))},
      {"v_max", c_initialiser(std::span<const float>(v_max.data(), 3))},
      {"command_limit", c_initialiser(std::span<const float>(command_limit.data(), 3))},
      {"obs_lo", c_initialiser(kObservationLo)},
      {"obs_hi", c_initialiser(kObservationHi)},
      {"output_decay", c_float(decay)},
      {"output_keep", c_float(1.0F - decay)},
  };
  CModule m;
  m.prefix = std::string(prefix);
  m.header = render(detail::kCHeaderTemplate, vars, flags);
  m.source = render(detail::kCSourceTemplate, vars, flags);
  return m;
}

CExportResult export_c_module(const fs::path& weights, const fs::path& out_dir, const SnnModelConfig* expected,
                              std::string_view prefix) {
  if (!valid_c_prefix(prefix)) {
    throw std::invalid_argument(fmt::format(
        "--prefix '{}' is not a valid C name for the module: use [a-z_][a-z0-9_]*, at most {} characters", prefix,
        kMaxPrefixLength));
  }
  std::vector<std::uint8_t> bytes;
  try {
    bytes = read_file_bytes(weights);
  } catch (const std::runtime_error& e) {
    throw CheckpointError(e.what());
  }
  // A safetensors file opens with its header's length (8 bytes) and the JSON header: say so
  // plainly for a file that does not, rather than report a nonsensical header length.
  if (bytes.size() < 10 || bytes[8] != '{') {
    throw CheckpointError(fmt::format("{}: not a safetensors file (it does not start with a header length and a "
                                      "JSON header), so not SNN weights",
                                      weights.string()));
  }
  // Everything that can be wrong with the input is found here, before anything is written.
  const SnnWeights w = decode_weights(bytes, weights.string(), expected);
  CExportResult result;
  result.provenance = {weights.filename().string(), sha256_hex(bytes), c_exporter_version()};
  const CModule m = render_c_module(w.model, w.params, result.provenance, prefix);

  std::error_code ec;
  const bool created = !fs::exists(out_dir, ec) && fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error(fmt::format("{}: cannot create the directory: {}", out_dir.string(), ec.message()));
  result.header = out_dir / (m.prefix + ".h");
  result.source = out_dir / (m.prefix + ".c");
  // Both files go to temporaries first; only when both are complete are they renamed into place.
  const fs::path tmp_header = out_dir / fmt::format(".{}.h.partial-{}", m.prefix, ::getpid());
  const fs::path tmp_source = out_dir / fmt::format(".{}.c.partial-{}", m.prefix, ::getpid());
  const auto as_bytes = [](const std::string& s) {
    return std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  };
  bool header_renamed = false;
  try {
    write_file_atomic(tmp_header, as_bytes(m.header));
    write_file_atomic(tmp_source, as_bytes(m.source));
    fs::rename(tmp_header, result.header);
    header_renamed = true;
    fs::rename(tmp_source, result.source);
  } catch (const std::exception& e) {
    fs::remove(tmp_header, ec);
    fs::remove(tmp_source, ec);
    if (header_renamed) fs::remove(result.header, ec);  // a new header without its source would not build
    if (created) fs::remove_all(out_dir, ec);
    throw std::runtime_error(fmt::format("writing the C module into {} failed, nothing written: {}", out_dir.string(),
                                         e.what()));
  }
  return result;
}

}  // namespace spikeservo::snn
