#include "spikeservo/snn/safetensors.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <tuple>

namespace spikeservo::snn {

static_assert(std::endian::native == std::endian::little, "safetensors data is little-endian; add byte swapping");

namespace {

// The reference implementation refuses headers above 100 MB; so do we (it bounds the allocation).
constexpr std::uint64_t kMaxHeaderBytes = 100'000'000;

using Json = nlohmann::json;

std::string shape_text(const std::vector<std::uint64_t>& shape) {
  return fmt::format("[{}]", fmt::join(shape, ", "));
}

// nlohmann keeps the last of duplicate keys silently; a duplicated tensor name is a corrupt file.
struct DuplicateKey {
  std::string key;
};

Json parse_header_json(std::string_view text) {
  std::vector<std::set<std::string>> open_objects;
  const Json::parser_callback_t cb = [&](int, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        open_objects.emplace_back();
        break;
      case Json::parse_event_t::object_end:
        if (!open_objects.empty()) open_objects.pop_back();
        break;
      case Json::parse_event_t::key:
        if (!open_objects.empty() && !open_objects.back().insert(parsed.get<std::string>()).second) {
          throw DuplicateKey{parsed.get<std::string>()};
        }
        break;
      default:
        break;
    }
    return true;
  };
  try {
    return Json::parse(text.begin(), text.end(), cb);
  } catch (const DuplicateKey& d) {
    throw SafetensorsError(fmt::format("header has the key \"{}\" twice", d.key));
  } catch (const Json::exception& e) {
    throw SafetensorsError(fmt::format("header is not valid JSON ({})", e.what()));
  }
}

std::uint64_t as_u64(const Json& j, const std::string& what) {
  if (!j.is_number_unsigned()) throw SafetensorsError(fmt::format("{} must be a non-negative integer", what));
  return j.get<std::uint64_t>();
}

TensorInfo parse_tensor_entry(const std::string& name, const Json& j) {
  if (!j.is_object()) throw SafetensorsError(fmt::format("tensor \"{}\": entry must be an object", name));
  for (const auto& [key, _] : j.items()) {
    if (key != "dtype" && key != "shape" && key != "data_offsets") {
      throw SafetensorsError(fmt::format("tensor \"{}\": unknown field \"{}\"", name, key));
    }
  }
  TensorInfo t;
  if (!j.contains("dtype") || !j["dtype"].is_string()) {
    throw SafetensorsError(fmt::format("tensor \"{}\": missing or non-string \"dtype\"", name));
  }
  t.dtype = j["dtype"].get<std::string>();
  if (dtype_size(t.dtype) == 0) throw SafetensorsError(fmt::format("tensor \"{}\": unknown dtype \"{}\"", name, t.dtype));
  if (!j.contains("shape") || !j["shape"].is_array()) {
    throw SafetensorsError(fmt::format("tensor \"{}\": missing or non-array \"shape\"", name));
  }
  for (const auto& d : j["shape"]) t.shape.push_back(as_u64(d, fmt::format("tensor \"{}\": every shape entry", name)));
  if (!j.contains("data_offsets") || !j["data_offsets"].is_array() || j["data_offsets"].size() != 2) {
    throw SafetensorsError(fmt::format("tensor \"{}\": \"data_offsets\" must be [begin, end]", name));
  }
  t.begin = as_u64(j["data_offsets"][0], fmt::format("tensor \"{}\": data_offsets[0]", name));
  t.end = as_u64(j["data_offsets"][1], fmt::format("tensor \"{}\": data_offsets[1]", name));
  if (t.end < t.begin) {
    throw SafetensorsError(fmt::format("tensor \"{}\": data_offsets [{}, {}] end before they begin", name, t.begin, t.end));
  }
  // numel * element size, refusing overflow rather than wrapping to a plausible length.
  std::uint64_t bytes = dtype_size(t.dtype);
  for (const auto d : t.shape) {
    if (d != 0 && bytes > std::numeric_limits<std::uint64_t>::max() / d) {
      throw SafetensorsError(fmt::format("tensor \"{}\": shape {} is too large", name, shape_text(t.shape)));
    }
    bytes *= d;
  }
  if (bytes != t.end - t.begin) {
    throw SafetensorsError(fmt::format("tensor \"{}\": shape {} of {} needs {} bytes but data_offsets [{}, {}] span {}",
                                       name, shape_text(t.shape), t.dtype, bytes, t.begin, t.end, t.end - t.begin));
  }
  return t;
}

}  // namespace

std::size_t dtype_size(std::string_view dtype) {
  static const std::map<std::string_view, std::size_t> sizes{
      {"BOOL", 1}, {"U8", 1},  {"I8", 1},   {"F8_E4M3", 1}, {"F8_E5M2", 1}, {"I16", 2}, {"U16", 2}, {"F16", 2},
      {"BF16", 2}, {"I32", 4}, {"U32", 4},  {"F32", 4},     {"F64", 8},     {"I64", 8}, {"U64", 8}};
  const auto it = sizes.find(dtype);
  return it == sizes.end() ? 0 : it->second;
}

SafetensorsView parse_safetensors(std::span<const std::uint8_t> file) {
  if (file.size() < 8) {
    throw SafetensorsError(fmt::format("file is {} bytes, shorter than the 8-byte header length", file.size()));
  }
  std::uint64_t n = 0;
  for (int k = 7; k >= 0; --k) n = (n << 8) | file[static_cast<std::size_t>(k)];
  if (n == 0) throw SafetensorsError("header length is 0");
  if (n > kMaxHeaderBytes) throw SafetensorsError(fmt::format("header length {} exceeds the 100 MB limit", n));
  if (n > file.size() - 8) {
    throw SafetensorsError(
        fmt::format("header length {} exceeds the {} bytes after it (truncated file?)", n, file.size() - 8));
  }
  const std::string_view text(reinterpret_cast<const char*>(file.data() + 8), static_cast<std::size_t>(n));
  if (text.front() != '{') throw SafetensorsError("header does not start with '{'");
  const Json header = parse_header_json(text);
  if (!header.is_object()) throw SafetensorsError("header is not a JSON object");

  SafetensorsView view;
  view.data = file.subspan(8 + static_cast<std::size_t>(n));
  for (const auto& [key, value] : header.items()) {
    if (key == "__metadata__") {
      if (!value.is_object()) throw SafetensorsError("__metadata__ must be an object of strings");
      for (const auto& [mk, mv] : value.items()) {
        if (!mv.is_string()) throw SafetensorsError(fmt::format("__metadata__ \"{}\" is not a string", mk));
        view.metadata.emplace(mk, mv.get<std::string>());
      }
      continue;
    }
    view.tensors.emplace(key, parse_tensor_entry(key, value));
  }

  // The data section must be covered exactly: sorted by offset, each tensor starts where the
  // previous one ended, and the last ends at the end of the file.
  std::vector<std::pair<const std::string*, const TensorInfo*>> order;
  for (const auto& [name, t] : view.tensors) order.emplace_back(&name, &t);
  std::sort(order.begin(), order.end(),
            [](const auto& a, const auto& b) { return std::tie(a.second->begin, a.second->end) < std::tie(b.second->begin, b.second->end); });
  std::uint64_t cursor = 0;
  const std::string* previous = nullptr;
  for (const auto& [name, t] : order) {
    if (t->end > view.data.size()) {
      throw SafetensorsError(fmt::format("tensor \"{}\": data_offsets [{}, {}] run past the {}-byte data section", *name,
                                         t->begin, t->end, view.data.size()));
    }
    if (t->begin < cursor) {
      throw SafetensorsError(fmt::format("tensors \"{}\" and \"{}\" overlap (data_offsets begin {} < {})", *previous, *name,
                                         t->begin, cursor));
    }
    if (t->begin > cursor) {
      throw SafetensorsError(fmt::format("gap of {} bytes before tensor \"{}\" (data_offsets begin {}, expected {})",
                                         t->begin - cursor, *name, t->begin, cursor));
    }
    cursor = t->end;
    previous = name;
  }
  if (cursor != view.data.size()) {
    throw SafetensorsError(
        fmt::format("{} bytes after the last tensor are not covered by any tensor", view.data.size() - cursor));
  }
  return view;
}

std::vector<std::uint8_t> serialize_safetensors(std::vector<F32Tensor> tensors,
                                                const std::map<std::string, std::string>& metadata) {
  std::sort(tensors.begin(), tensors.end(), [](const F32Tensor& a, const F32Tensor& b) { return a.name < b.name; });
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::uint64_t offset = 0;
  for (const auto& t : tensors) {
    std::uint64_t numel = 1;
    for (const auto d : t.shape) numel *= d;
    if (numel != t.values.size()) {
      throw std::invalid_argument(fmt::format("tensor {}: shape {} but {} values", t.name, shape_text(t.shape), t.values.size()));
    }
    const std::uint64_t bytes = numel * sizeof(float);
    header[t.name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
  }
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // keeps the data 8-byte aligned, as the Rust writer does
  std::vector<std::uint8_t> out(8 + text.size() + offset);
  const std::uint64_t n = text.size();
  for (int k = 0; k < 8; ++k) out[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(n >> (8 * k));
  std::memcpy(out.data() + 8, text.data(), text.size());
  std::uint8_t* p = out.data() + 8 + text.size();
  for (const auto& t : tensors) {
    std::memcpy(p, t.values.data(), t.values.size() * sizeof(float));
    p += t.values.size() * sizeof(float);
  }
  return out;
}

std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::runtime_error(fmt::format("{}: no such file", path.string()));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno)));
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::size_t>(in.tellg());
  in.seekg(0, std::ios::beg);
  std::vector<std::uint8_t> bytes(size);
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size))) {
    throw std::runtime_error(fmt::format("{}: read failed", path.string()));
  }
  return bytes;
}

void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  const std::filesystem::path dir = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  std::string tmp = (dir / ("." + path.filename().string() + ".tmp.XXXXXX")).string();
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw std::runtime_error(fmt::format("{}: cannot create a temporary file in {}: {}", path.string(), dir.string(), std::strerror(errno)));
  const auto fail = [&](std::string_view what) {
    const int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("{}: {}: {}", path.string(), what, std::strerror(err)));
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fchmod(fd, 0644) != 0) fail("chmod failed");
  if (::fsync(fd) != 0) fail("fsync failed");
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("{}: close failed: {}", path.string(), std::strerror(err)));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("{}: rename failed: {}", path.string(), std::strerror(err)));
  }
  // The rename is durable only once the directory entry is.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace spikeservo::snn
