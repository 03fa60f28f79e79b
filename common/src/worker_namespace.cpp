#include "spikeservo/common/worker_namespace.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>

namespace spikeservo {

std::optional<std::string> namespace_problem(std::string_view ns) {
  if (ns.empty()) return std::nullopt;
  const auto letter = [](char c) { return std::isalpha(static_cast<unsigned char>(c)) != 0; };
  const auto tail = [&](char c) { return letter(c) || std::isdigit(static_cast<unsigned char>(c)) != 0 || c == '_'; };
  if (ns.size() > 32 || !letter(ns.front()) || !std::all_of(ns.begin() + 1, ns.end(), tail)) {
    return "a namespace is a letter followed by at most 31 letters, digits or '_' (e.g. w1), not '" + std::string(ns) +
           "'";
  }
  return std::nullopt;
}

std::string qualified_node_name(std::string_view ns, std::string_view node) {
  return ns.empty() ? std::string(node) : std::string(ns) + "/" + std::string(node);
}

std::string_view namespace_of(std::string_view qualified_node) {
  const auto slash = qualified_node.rfind('/');
  return slash == std::string_view::npos ? std::string_view{} : qualified_node.substr(0, slash);
}

std::string worker_namespace(std::uint32_t index, std::uint32_t workers) {
  return workers <= 1 ? std::string() : "w" + std::to_string(index + 1);
}

}  // namespace spikeservo
