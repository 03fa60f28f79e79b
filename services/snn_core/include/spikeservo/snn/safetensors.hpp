#pragma once
// The safetensors container (huggingface/safetensors, docs "Format"): an 8-byte little-endian
// header length N, N bytes of JSON header ({"name": {"dtype", "shape", "data_offsets"}, ...,
// optional "__metadata__": {string: string}}), then the raw little-endian tensor bytes, which the
// tensors must cover exactly, without gaps or overlaps. Parsing checks all of that and names the
// problem; it never trusts an offset or a length.

#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace spikeservo::snn {

class SafetensorsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TensorInfo {
  std::string dtype;                 // "F32", "F64", "BF16", ...
  std::vector<std::uint64_t> shape;  // row-major
  std::uint64_t begin = 0;           // data_offsets, relative to the start of the data section
  std::uint64_t end = 0;
};

// A parsed file. `data` views the caller's buffer: keep it alive while using the view.
struct SafetensorsView {
  std::map<std::string, TensorInfo> tensors;
  std::map<std::string, std::string> metadata;
  std::span<const std::uint8_t> data;

  [[nodiscard]] std::span<const std::uint8_t> bytes_of(const TensorInfo& t) const {
    return data.subspan(static_cast<std::size_t>(t.begin), static_cast<std::size_t>(t.end - t.begin));
  }
};

// Bytes per element of a safetensors dtype; 0 if the name is unknown.
std::size_t dtype_size(std::string_view dtype);

// Throws SafetensorsError with the reason (no source prefix; callers add the file name).
SafetensorsView parse_safetensors(std::span<const std::uint8_t> file);

struct F32Tensor {
  std::string name;
  std::vector<std::uint64_t> shape;
  std::vector<float> values;  // row-major
};

// Tensors are laid out in name order (as the Python writer does for one dtype), the header is
// padded with spaces to a multiple of 8 bytes, and __metadata__ comes first.
std::vector<std::uint8_t> serialize_safetensors(std::vector<F32Tensor> tensors,
                                                const std::map<std::string, std::string>& metadata);

// Whole-file read; throws std::runtime_error naming the path.
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path);

// Writes a temporary file in the same directory, fsyncs it, renames it over `path` and fsyncs the
// directory: a reader sees the old file or the new one, never a partial one. Throws
// std::runtime_error naming the path (the temporary is removed).
void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);

}  // namespace spikeservo::snn
