#pragma once
// YAML-backed configuration: plain structs with defaults, mapped from YAML and checked.
//
// A config struct lists its fields once, in a visit() template, and checks itself in validate():
//
//   struct PidGains {
//     double kp = 25.0;
//     template <class V> void visit(V& v) { v("kp", kp); }
//     void validate(const config::Checker& at) const { at.non_negative("kp", kp); }
//   };
//
// Loading rejects unknown keys and wrongly typed values, naming the full key path, the file and
// the line; validate() then rejects out-of-range values, again naming the key.

#include <Eigen/Core>
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>
#include <concepts>
#include <filesystem>
#include <limits>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace spikeservo::config {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::string join_key(std::string_view prefix, std::string_view key);

// Range checks that name the offending key in their error.
class Checker {
 public:
  Checker() = default;
  explicit Checker(std::string prefix) : prefix_(std::move(prefix)) {}

  [[nodiscard]] Checker at(std::string_view key) const { return Checker(join_key(prefix_, key)); }
  [[nodiscard]] std::string path(std::string_view key) const { return join_key(prefix_, key); }

  void require(bool ok, std::string_view key, std::string_view what) const;
  void positive(std::string_view key, double value) const;
  void non_negative(std::string_view key, double value) const;
  void in_range(std::string_view key, double value, double lo, double hi) const;
  template <int N>
  void all_positive(std::string_view key, const Eigen::Matrix<double, N, 1>& v) const {
    for (int i = 0; i < N; ++i) require(v[i] > 0.0, key, "every component must be > 0");
  }
  template <int N>
  void all_non_negative(std::string_view key, const Eigen::Matrix<double, N, 1>& v) const {
    for (int i = 0; i < N; ++i) require(v[i] >= 0.0, key, "every component must be >= 0");
  }

 private:
  std::string prefix_;
};

namespace detail {
struct NullVisitor {
  template <class T>
  void operator()(std::string_view, T&) {}
};
}  // namespace detail

// Eigen matrices have a visit() member of their own; they are read as lists instead.
template <class T>
concept Visitable = requires(T& t, detail::NullVisitor& v) { t.visit(v); } && !requires { T::RowsAtCompileTime; };

template <class T>
concept Validatable = requires(const T& t, const Checker& c) { t.validate(c); };

// Enumerations opt in by providing, next to the enum (found by ADL):
//   bool parse_config_enum(std::string_view text, E& out);  std::string_view to_string(E);
template <class E>
concept ConfigEnum = std::is_enum_v<E> && requires(std::string_view s, E& e) {
  { parse_config_enum(s, e) } -> std::same_as<bool>;
  { to_string(e) } -> std::convertible_to<std::string_view>;
};

// Walks a YAML mapping alongside a struct's visit(); remembers which keys it consumed.
class YamlReader {
 public:
  // `overridden` lists key paths set by --set: errors there name the flag, not a file line.
  YamlReader(YAML::Node node, std::string path, std::string source, const std::set<std::string>* overridden = nullptr)
      : node_(std::move(node)), path_(std::move(path)), source_(std::move(source)), overridden_(overridden) {}

  template <class T>
  void operator()(std::string_view key, T& field) {
    known_.emplace(key);
    const YAML::Node child = std::as_const(node_)[std::string(key)];  // const: never inserts
    if (!child.IsDefined() || child.IsNull()) return;  // absent: keep the default
    read(child, join_key(path_, key), field);
  }

  // Throws if the mapping holds a key the struct does not declare (typos must not pass silently).
  void reject_unknown_keys() const;

 private:
  [[noreturn]] void fail(const YAML::Node& at, const std::string& key, std::string_view what) const;
  // "file:line" for a key read from the file, "file (--set key)" for one set on the command line.
  [[nodiscard]] std::string where(const YAML::Node& at, const std::string& key) const;

  template <class T>
  void read(const YAML::Node& n, const std::string& key, T& out) {
    if constexpr (Visitable<T>) {
      if (!n.IsMap()) fail(n, key, "expected a mapping of keys");
      YamlReader sub(n, key, source_, overridden_);
      out.visit(sub);
      sub.reject_unknown_keys();
    } else if constexpr (std::is_same_v<T, bool>) {
      out = scalar_as<bool>(n, key, "true or false");
    } else if constexpr (std::is_integral_v<T>) {
      const std::string text = scalar_text(n, key);
      if (std::is_unsigned_v<T> && !text.empty() && text.front() == '-') {
        fail(n, key, "expected a non-negative whole number, got '" + text + "'");
      }
      out = scalar_as<T>(n, key, "a whole number");
    } else if constexpr (std::is_floating_point_v<T>) {
      out = scalar_as<T>(n, key, "a number");
      if (!std::isfinite(out)) fail(n, key, "expected a finite number");
    } else if constexpr (std::is_same_v<T, std::string>) {
      out = scalar_text(n, key);
    } else if constexpr (ConfigEnum<T>) {
      const std::string text = scalar_text(n, key);
      if (!parse_config_enum(text, out)) fail(n, key, "unrecognised value '" + text + "'");
    } else if constexpr (requires { T::RowsAtCompileTime; }) {
      constexpr int N = T::RowsAtCompileTime;
      static_assert(N > 0 && T::ColsAtCompileTime == 1, "only fixed-size Eigen vectors");
      if (!n.IsSequence() || static_cast<int>(n.size()) != N) {
        fail(n, key, "expected a list of " + std::to_string(N) + " numbers");
      }
      for (int i = 0; i < N; ++i) read(n[static_cast<std::size_t>(i)], key + "[" + std::to_string(i) + "]", out[i]);
    } else if constexpr (requires { std::tuple_size<T>::value; }) {
      constexpr std::size_t N = std::tuple_size<T>::value;
      if (!n.IsSequence() || n.size() != N) fail(n, key, "expected a list of " + std::to_string(N) + " values");
      for (std::size_t i = 0; i < N; ++i) read(n[i], key + "[" + std::to_string(i) + "]", out[i]);
    } else if constexpr (requires(T v) { v.push_back(typename T::value_type{}); }) {
      if (!n.IsSequence()) fail(n, key, "expected a list");
      out.clear();
      for (std::size_t i = 0; i < n.size(); ++i) {
        typename T::value_type item{};
        read(n[i], key + "[" + std::to_string(i) + "]", item);
        out.push_back(std::move(item));
      }
    } else {
      static_assert(sizeof(T) == 0, "unsupported config field type");
    }
  }

  std::string scalar_text(const YAML::Node& n, const std::string& key) const;

  template <class T>
  T scalar_as(const YAML::Node& n, const std::string& key, std::string_view expected) const {
    const std::string text = scalar_text(n, key);
    try {
      return n.as<T>();
    } catch (const YAML::Exception&) {
      fail(n, key, "expected " + std::string(expected) + ", got '" + text + "'");
    }
  }

  YAML::Node node_;
  std::string path_;
  std::string source_;
  const std::set<std::string>* overridden_ = nullptr;
  std::set<std::string, std::less<>> known_;
};

// Serialises a config back to YAML (for --print-config and run records).
class YamlWriter {
 public:
  template <class T>
  void operator()(std::string_view key, const T& field) {
    node_[std::string(key)] = to_node(field);
  }
  [[nodiscard]] const YAML::Node& node() const { return node_; }

  template <class T>
  static YAML::Node to_node(const T& v) {
    if constexpr (Visitable<T>) {
      YamlWriter w;
      const_cast<T&>(v).visit(w);  // visit() is declared once, non-const; it does not mutate here
      return w.node_;
    } else if constexpr (ConfigEnum<T>) {
      return YAML::Node(std::string(to_string(v)));
    } else if constexpr (std::is_floating_point_v<T>) {
      return YAML::Node(fmt::format("{}", v));  // shortest text that reads back exactly: 0.04, not 0.04000000000000001
    } else if constexpr (requires { T::RowsAtCompileTime; }) {
      YAML::Node n(YAML::NodeType::Sequence);
      for (int i = 0; i < T::RowsAtCompileTime; ++i) n.push_back(to_node(v[i]));
      n.SetStyle(YAML::EmitterStyle::Flow);
      return n;
    } else if constexpr (requires { std::tuple_size<T>::value; } ||
                         (requires { v.begin(); } && !std::is_same_v<T, std::string>)) {
      YAML::Node n(YAML::NodeType::Sequence);
      for (const auto& item : v) n.push_back(to_node(item));
      n.SetStyle(YAML::EmitterStyle::Flow);
      return n;
    } else {
      return YAML::Node(v);
    }
  }

 private:
  YAML::Node node_{YAML::NodeType::Map};
};

// Parses a YAML file; a missing file or a syntax error is a ConfigError naming file and line.
YAML::Node load_yaml_file(const std::filesystem::path& file);

// Applies "a.b.c=value" onto a YAML tree (value parsed as YAML, so "[1, 2, 3]" is a list).
void apply_override(YAML::Node& root, std::string_view assignment);

// The key path of an override assignment ("a.b=1" -> "a.b").
std::string override_key(std::string_view assignment);

template <Visitable T>
T from_yaml(const YAML::Node& root, const std::string& source, const std::set<std::string>& overridden = {}) {
  T cfg{};
  if (root.IsDefined() && !root.IsNull()) {
    if (!root.IsMap()) throw ConfigError(source + ": expected a mapping of keys at the top level");
    YamlReader reader(root, "", source, &overridden);
    cfg.visit(reader);
    reader.reject_unknown_keys();
  }
  if constexpr (Validatable<T>) {
    try {
      cfg.validate(Checker{});
    } catch (const ConfigError& e) {
      throw ConfigError(source + ": " + e.what());
    }
  }
  return cfg;
}

// Loads `file` (empty path = defaults only), applies `overrides` in order, maps and validates.
template <Visitable T>
T load_file(const std::filesystem::path& file, std::span<const std::string> overrides = {}) {
  YAML::Node root = file.empty() ? YAML::Node(YAML::NodeType::Map) : load_yaml_file(file);
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  std::set<std::string> overridden;
  for (const auto& o : overrides) {
    apply_override(root, o);
    overridden.insert(override_key(o));
  }
  const std::string source = file.empty() ? std::string("<defaults>") : file.string();
  return from_yaml<T>(root, source, overridden);
}

template <Visitable T>
std::string to_yaml_string(const T& cfg) {
  YAML::Emitter out;
  out << YamlWriter::to_node(cfg);
  return out.c_str();
}

}  // namespace spikeservo::config
