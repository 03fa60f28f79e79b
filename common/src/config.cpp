#include "spikeservo/common/config.hpp"

#include <fmt/format.h>

namespace spikeservo::config {

std::string join_key(std::string_view prefix, std::string_view key) {
  if (prefix.empty()) return std::string(key);
  return fmt::format("{}.{}", prefix, key);
}

void Checker::require(bool ok, std::string_view key, std::string_view what) const {
  if (!ok) throw ConfigError(fmt::format("{}: {}", path(key), what));
}

void Checker::positive(std::string_view key, double value) const {
  require(std::isfinite(value) && value > 0.0, key, fmt::format("must be > 0 (got {})", value));
}

void Checker::non_negative(std::string_view key, double value) const {
  require(std::isfinite(value) && value >= 0.0, key, fmt::format("must be >= 0 (got {})", value));
}

void Checker::in_range(std::string_view key, double value, double lo, double hi) const {
  require(std::isfinite(value) && value >= lo && value <= hi, key,
          fmt::format("must be in [{}, {}] (got {})", lo, hi, value));
}

std::string override_key(std::string_view assignment) {
  return std::string(assignment.substr(0, assignment.find('=')));
}

std::string YamlReader::where(const YAML::Node& at, const std::string& key) const {
  if (overridden_ != nullptr) {
    for (const auto& o : *overridden_) {
      if (key == o || key.starts_with(o + ".") || key.starts_with(o + "[")) return fmt::format("{} (--set {})", source_, o);
    }
  }
  const int line = at.Mark().line;
  return line >= 0 ? fmt::format("{}:{}", source_, line + 1) : source_;
}

void YamlReader::reject_unknown_keys() const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    const auto key = kv.first.as<std::string>();
    if (known_.contains(key)) continue;
    std::string known;
    for (const auto& k : known_) known += (known.empty() ? "" : ", ") + k;
    const std::string full = join_key(path_, key);
    throw ConfigError(fmt::format("{}: unknown key '{}' (allowed here: {})", where(kv.first, full), full, known));
  }
}

void YamlReader::fail(const YAML::Node& at, const std::string& key, std::string_view what) const {
  throw ConfigError(fmt::format("{}: {}: {}", where(at, key), key, what));
}

std::string YamlReader::scalar_text(const YAML::Node& n, const std::string& key) const {
  if (!n.IsScalar()) fail(n, key, "expected a single value, not a list or mapping");
  return n.Scalar();
}

YAML::Node load_yaml_file(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw ConfigError(fmt::format("{}: config file not found", file.string()));
  }
  try {
    return YAML::LoadFile(file.string());
  } catch (const YAML::ParserException& e) {
    throw ConfigError(fmt::format("{}:{}: YAML syntax error: {}", file.string(), e.mark.line + 1, e.msg));
  } catch (const YAML::Exception& e) {
    throw ConfigError(fmt::format("{}: cannot read: {}", file.string(), e.what()));
  }
}

void apply_override(YAML::Node& root, std::string_view assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    throw ConfigError(fmt::format("override '{}': expected key.path=value", assignment));
  }
  const std::string path(assignment.substr(0, eq));
  const std::string value_text(assignment.substr(eq + 1));
  YAML::Node value;
  try {
    value = YAML::Load(value_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(fmt::format("override '{}': value is not valid YAML: {}", assignment, e.what()));
  }
  // Walk with explicit node handles: yaml-cpp's operator[] on a temporary would not attach.
  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const auto dot = path.find('.', start);
    parts.push_back(path.substr(start, dot - start));
    if (parts.back().empty()) throw ConfigError(fmt::format("override '{}': empty key segment", assignment));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  std::vector<YAML::Node> chain{root};
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (next.IsDefined() && !next.IsNull() && !next.IsMap()) {
      throw ConfigError(fmt::format("override '{}': '{}' is not a mapping", assignment, parts[i]));
    }
    if (!next.IsDefined() || next.IsNull()) {
      chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = chain.back()[parts[i]];
    }
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
}

}  // namespace spikeservo::config
