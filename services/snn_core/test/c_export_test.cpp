// The C exporter (spikeservo-snn export-c): what it writes, that it writes the same bytes for the
// same input, and that bad input is refused naming the file with nothing written. What the
// written C computes is checked against SnnPolicy in c_module_test.cpp, and on the emulated MCU
// in deploy/mcu/test/.
#include "snn_test_support.hpp"
#include "spikeservo/snn/c_export.hpp"
#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

namespace spikeservo::snn {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

std::string slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  if (!fs::exists(dir)) return names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

class SnnExportC : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string t = (fs::temp_directory_path() / "snn-export-c-test-XXXXXX").string();
    dir_ = ::mkdtemp(t.data());
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  [[nodiscard]] fs::path path(const std::string& name) const { return dir_ / name; }
  void write_bytes(const std::string& name, const std::vector<std::uint8_t>& bytes) const {
    std::ofstream(path(name), std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                                      static_cast<std::streamsize>(bytes.size()));
  }
  struct Result {
    int code = -1;
    std::string err;
  };
  Result cli(const std::string& args) const {
    const std::string cmd = fmt::format("{} {} >/dev/null 2>{}", SPIKESERVO_SNN_CLI, args, path("stderr").string());
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(path("stderr"))};
  }
  // Seeded weights of `model` saved as `name`.
  fs::path weights(const std::string& name, const SnnModelConfig& model = SnnModelConfig{}, std::uint64_t seed = 4) const {
    save_weights(path(name), model, SnnParams<float>::pytorch_default(model, seed));
    return path(name);
  }
  fs::path dir_;
};

TEST(CExportSha256, MatchesTheFips180TestVector) {
  const std::string abc = "abc";
  EXPECT_EQ(sha256_hex({reinterpret_cast<const std::uint8_t*>(abc.data()), abc.size()}),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(CExportPrefix, OnlyLowerCaseCIdentifiersOfAtMost40CharactersAreAccepted) {
  EXPECT_TRUE(valid_c_prefix("spikeservo_policy"));
  EXPECT_TRUE(valid_c_prefix("_p2"));
  EXPECT_TRUE(valid_c_prefix(std::string(40, 'a')));
  EXPECT_FALSE(valid_c_prefix(std::string(41, 'a')));
  EXPECT_FALSE(valid_c_prefix(""));
  EXPECT_FALSE(valid_c_prefix("2fast"));
  EXPECT_FALSE(valid_c_prefix("Policy"));
  EXPECT_FALSE(valid_c_prefix("my-policy"));
  EXPECT_FALSE(valid_c_prefix("../x"));
}

TEST(CExportRender, TheSameInputGivesTheSameBytesAndThePrefixNamesEverySymbol) {
  const SnnModelConfig m;
  const auto p = SnnParams<float>::pytorch_default(m, 9);
  const CModuleProvenance prov{"w.safetensors", std::string(64, 'a'), "spikeservo-snn test"};
  const CModule a = render_c_module(m, p, prov);
  const CModule b = render_c_module(m, p, prov);
  EXPECT_EQ(a.header, b.header);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.prefix, "spikeservo_policy");
  EXPECT_THAT(a.header, HasSubstr("void spikeservo_policy_reset(spikeservo_policy_state* state);"));
  EXPECT_THAT(a.header,
              HasSubstr("uint32_t spikeservo_policy_step(spikeservo_policy_state* state, const float obs[6], float cmd[3]);"));
  EXPECT_THAT(a.header, HasSubstr("#define SPIKESERVO_POLICY_NEURONS 128"));
  EXPECT_THAT(a.source, HasSubstr("static const float spikeservo_policy_fc2_weight[128][64] = {"));
  EXPECT_THAT(a.source, HasSubstr("#include <math.h>"));
  EXPECT_THAT(a.source, Not(HasSubstr("malloc")));
  EXPECT_THAT(a.source, Not(HasSubstr("{{")));
  EXPECT_THAT(a.header, Not(HasSubstr("{{")));

  const CModule c = render_c_module(m, p, prov, "other");
  EXPECT_THAT(c.source, HasSubstr("static const float other_fc2_weight[128][64]"));
  EXPECT_THAT(c.source, Not(HasSubstr("spikeservo_policy")));
  EXPECT_THAT(c.header, HasSubstr("#define OTHER_NEURONS 128"));
}

TEST(CExportRender, TheHeaderRecordsTheModelConfigTheWeightsHashAndTheExporterVersion) {
  SnnModelConfig m;
  m.v_th = 0.35;
  const CModuleProvenance prov{"latest.safetensors", "0123abcd", c_exporter_version()};
  const CModule c = render_c_module(m, SnnParams<float>::pytorch_default(m, 1), prov);
  EXPECT_THAT(c.header, HasSubstr("weights:  latest.safetensors"));
  EXPECT_THAT(c.header, HasSubstr("sha256:   0123abcd"));
  EXPECT_THAT(c.header, HasSubstr("exporter: spikeservo-snn " SPIKESERVO_TEST_VERSION));
  EXPECT_THAT(c.header, HasSubstr(" *     v_th: 0.35\n"));
  EXPECT_THAT(c.header, HasSubstr(" *     output_decay: 0.8\n"));
  EXPECT_THAT(c.header, HasSubstr(" *     v_max_mps: [0.35, 0.35, 0.25]\n"));
}

TEST(CExportRender, TheLeakyOutputStateExistsOnlyWhenTheModelHasALeakyOutput) {
  SnnModelConfig m;
  m.output_stages = 2;
  const CModuleProvenance prov{"w", "h", "v"};
  const CModule leaky = render_c_module(m, SnnParams<float>::pytorch_default(m, 1), prov);
  EXPECT_THAT(leaky.header, HasSubstr("float output[SPIKESERVO_POLICY_CMD_DIM][SPIKESERVO_POLICY_OUTPUT_STAGES];"));
  EXPECT_THAT(leaky.header, HasSubstr("#define SPIKESERVO_POLICY_OUTPUT_STAGES 2"));
  EXPECT_THAT(leaky.source, HasSubstr("spikeservo_policy_out_decay = 0.8f;"));
  EXPECT_THAT(leaky.source, HasSubstr("spikeservo_policy_out_keep = 0.19999999f;")) << "1 - d rounded in float";
  m.output_decay = 0.0;
  const CModule paper = render_c_module(m, SnnParams<float>::pytorch_default(m, 1), prov);
  EXPECT_THAT(paper.header, Not(HasSubstr("output[")));
  EXPECT_THAT(paper.header, HasSubstr("#define SPIKESERVO_POLICY_OUTPUT_STAGES 0"));
  EXPECT_THAT(paper.source, Not(HasSubstr("out_decay")));
}

TEST(CExportRender, OnlyAPrimedModelsModuleCarriesAPrimedFlagAndPrimesInItsFirstStep) {
  SnnModelConfig m;
  const CModuleProvenance prov{"w", "h", "v"};
  const CModule rest = render_c_module(m, SnnParams<float>::pytorch_default(m, 1), prov);
  EXPECT_THAT(rest.header, Not(HasSubstr("primed")));
  EXPECT_THAT(rest.source, Not(HasSubstr("primed")));
  EXPECT_THAT(rest.header, HasSubstr("#define SPIKESERVO_POLICY_PRIME_STEPS 0"));
  m.prime_steps = 50;
  const CModule primed = render_c_module(m, SnnParams<float>::pytorch_default(m, 1), prov);
  EXPECT_THAT(primed.header, HasSubstr("uint32_t primed;"));
  EXPECT_THAT(primed.header, HasSubstr("#define SPIKESERVO_POLICY_PRIME_STEPS 50"));
  EXPECT_THAT(primed.source, HasSubstr("state->primed = 0u;"));
  EXPECT_THAT(primed.source, HasSubstr("p < SPIKESERVO_POLICY_PRIME_STEPS"));
}

TEST(CExportRender, ParametersThatDoNotFitOrAreNotFiniteAreRefused) {
  const SnnModelConfig m;
  auto p = SnnParams<float>::pytorch_default(m, 1);
  const CModuleProvenance prov{"w", "h", "v"};
  SnnModelConfig other = m;
  other.neurons = 64;
  EXPECT_THROW((void)render_c_module(other, p, prov), std::invalid_argument);
  p.fc2_bias(3) = std::numeric_limits<float>::infinity();
  EXPECT_THROW((void)render_c_module(m, p, prov), std::invalid_argument);
  EXPECT_THROW((void)render_c_module(m, SnnParams<float>::pytorch_default(m, 1), prov, "Bad-Name"), std::invalid_argument);
}

TEST_F(SnnExportC, TheCliWritesNameHAndNameCWithTheDefaultPrefixAndTheFileHash) {
  const fs::path w = weights("W.safetensors");
  const Result r = cli(fmt::format("export-c --weights {} --out {}", w.string(), path("out").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(listing(path("out")), (std::vector<std::string>{"spikeservo_policy.c", "spikeservo_policy.h"}));
  const std::string header = slurp(path("out") / "spikeservo_policy.h");
  const auto bytes = read_file_bytes(w);
  EXPECT_THAT(header, HasSubstr("sha256:   " + sha256_hex(bytes)));
  EXPECT_THAT(header, HasSubstr("weights:  W.safetensors"));
  EXPECT_THAT(r.err, HasSubstr(sha256_hex(bytes)));
}

TEST_F(SnnExportC, TheSameWeightsExportToByteIdenticalFiles) {
  const fs::path w = weights("W.safetensors");
  ASSERT_EQ(cli(fmt::format("export-c --weights {} --out {} --prefix cf", w.string(), path("a").string())).code, 0);
  ASSERT_EQ(cli(fmt::format("export-c --weights {} --out {} --prefix cf", w.string(), path("b").string())).code, 0);
  EXPECT_EQ(slurp(path("a") / "cf.h"), slurp(path("b") / "cf.h"));
  EXPECT_EQ(slurp(path("a") / "cf.c"), slurp(path("b") / "cf.c"));
  // Exporting again over an existing module replaces it in place and leaves no temporaries.
  ASSERT_EQ(cli(fmt::format("export-c --weights {} --out {} --prefix cf", w.string(), path("a").string())).code, 0);
  EXPECT_EQ(listing(path("a")), (std::vector<std::string>{"cf.c", "cf.h"}));
}

TEST_F(SnnExportC, AConfigWhoseModelDiffersFromTheWeightsIsRefusedNamingTheKey) {
  const fs::path w = weights("W.safetensors");
  std::ofstream(path("C.yaml")) << "model:\n  v_th: 0.5\n";
  const Result r = cli(fmt::format("export-c --weights {} --out {} --config {}", w.string(), path("out").string(),
                                   path("C.yaml").string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(w.string()));
  EXPECT_THAT(r.err, HasSubstr("v_th"));
  EXPECT_FALSE(fs::exists(path("out"))) << "nothing written, not even the directory";
}

TEST_F(SnnExportC, AnInvalidPrefixIsAUsageErrorAndWritesNothing) {
  const fs::path w = weights("W.safetensors");
  const Result r = cli(fmt::format("export-c --weights {} --out {} --prefix 9lives", w.string(), path("out").string()));
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--prefix '9lives'"));
  EXPECT_FALSE(fs::exists(path("out")));
}

// Every kind of bad input: refused with the file's name and what is wrong, and an existing
// output directory keeps exactly what it had (no partial module, no temporary).
TEST_F(SnnExportC, BadInputIsRefusedNamingTheFileAndLeavesTheOutputAsItWas) {
  const SnnModelConfig m;
  const auto good = SnnParams<float>::pytorch_default(m, 2);
  fs::create_directory(path("out"));
  std::ofstream(path("out") / "spikeservo_policy.h") << "old header\n";
  std::ofstream(path("out") / "keep.txt") << "firmware file\n";

  // A gradient file: the same eight tensors, but not weights.
  SnnLoss<float> loss;
  write_bytes("grad.safetensors", encode_gradient(m, good, loss));
  // A training checkpoint: weights plus Adam moments, another format.
  SnnTrainer<float> trainer(SnnConfig{}, good);
  write_bytes("train.safetensors", encode_training_checkpoint(make_training_checkpoint(trainer)));
  // Not safetensors at all.
  std::ofstream(path("text.safetensors")) << "this is not a safetensors file, it is text\n";
  // A file whose fc2.weight has the wrong shape for its own model config.
  {
    std::vector<F32Tensor> t;
    SnnParams<float>::for_each(
        [&](std::string_view name, const auto& v) {
          std::vector<std::uint64_t> shape{static_cast<std::uint64_t>(v.rows())};
          if constexpr (std::decay_t<decltype(v)>::ColsAtCompileTime != 1) shape.push_back(static_cast<std::uint64_t>(v.cols()));
          if (name == "fc2.weight") shape[0] = 127;
          std::size_t count = 1;
          for (const auto d : shape) count *= d;
          t.push_back({std::string(name), shape, std::vector<float>(count, 0.1F)});
        },
        good);
    auto meta = model_metadata(m);
    meta["format"] = std::string(kWeightsFormat);
    write_bytes("shape.safetensors", serialize_safetensors(t, meta));
  }
  // A non-finite weight.
  {
    std::vector<std::uint8_t> bytes = encode_weights(m, good);
    const SafetensorsView v = parse_safetensors(bytes);
    const TensorInfo& info = v.tensors.at("readout.bias");
    const auto span = v.bytes_of(info);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const auto offset = static_cast<std::size_t>(span.data() - bytes.data()) + sizeof(float);
    std::memcpy(bytes.data() + offset, &nan, sizeof nan);
    write_bytes("nan.safetensors", bytes);
  }

  const std::vector<std::pair<std::string, std::string>> cases{
      {"grad.safetensors", "not a spikeservo-snn-weights file"},
      {"train.safetensors", "not a spikeservo-snn-weights file"},
      {"text.safetensors", "not a safetensors file"},
      {"shape.safetensors", "tensor \"fc2.weight\" has shape [127, 64], expected [128, 64]"},
      {"nan.safetensors", "tensor \"readout.bias\" holds a non-finite value (nan) at [1]"},
      {"missing.safetensors", "missing.safetensors"},
  };
  for (const auto& [file, what] : cases) {
    const Result r = cli(fmt::format("export-c --weights {} --out {}", path(file).string(), path("out").string()));
    EXPECT_EQ(r.code, 1) << file;
    EXPECT_THAT(r.err, HasSubstr(path(file).string())) << file;
    EXPECT_THAT(r.err, HasSubstr(what)) << file;
    EXPECT_EQ(listing(path("out")), (std::vector<std::string>{"keep.txt", "spikeservo_policy.h"})) << file;
    EXPECT_EQ(slurp(path("out") / "spikeservo_policy.h"), "old header\n") << file;
  }
  EXPECT_THROW((void)export_c_module(path("grad.safetensors"), path("new")), CheckpointError);
  EXPECT_FALSE(fs::exists(path("new")));
}

TEST_F(SnnExportC, AnUnwritableOutputDirectoryFailsClearlyAndLeavesNoTemporaries) {
  // A file where the directory should be: fails for root too.
  const fs::path w = weights("W.safetensors");
  std::ofstream(path("file")) << "x";
  EXPECT_THROW((void)export_c_module(w, path("file")), std::runtime_error);
  EXPECT_EQ(listing(dir_), (std::vector<std::string>{"W.safetensors", "file"}));
}

}  // namespace
}  // namespace spikeservo::snn
