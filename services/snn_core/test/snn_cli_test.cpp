// End to end: the built spikeservo-snn binary on small CSV files, against the library.
#include "snn_test_support.hpp"
#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <charconv>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace spikeservo::snn {
namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out, err;
};

class SnnCli : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string t = (fs::temp_directory_path() / "snn-cli-test-XXXXXX").string();
    dir_ = ::mkdtemp(t.data());
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  [[nodiscard]] std::string path(const std::string& name) const { return (dir_ / name).string(); }

  Result run(const std::string& args) const {
    const std::string cmd = fmt::format("{} {} >{} 2>{}", SPIKESERVO_SNN_CLI, args, path("stdout"), path("stderr"));
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(path("stdout")), slurp(path("stderr"))};
  }
  static std::string slurp(const std::string& file) {
    std::ifstream in(file, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  void write(const std::string& name, const std::string& text) const { std::ofstream(path(name), std::ios::binary) << text; }

  // A servo episode written as O.csv and Y.csv; returns the observations as the CLI parses them.
  Eigen::MatrixXd write_episode(Eigen::Index steps) const {
    Rng rng(17);
    const auto o = testing::servo_obs<double>(rng, steps);
    const auto y = testing::servo_expert<double>(o);
    std::string os = "q,dx,dy,s,gx,gy\n", ys = "vx,vy,vz\n";
    for (Eigen::Index t = 0; t < steps; ++t) {
      os += fmt::format("{},{},{},{},{},{}\n", o(0, t), o(1, t), o(2, t), o(3, t), o(4, t), o(5, t));
      ys += fmt::format("{},{},{}\n", y(0, t), y(1, t), y(2, t));
    }
    write("O.csv", os);
    write("Y.csv", ys);
    Eigen::MatrixXd both(9, steps);
    both << o, y;
    return both;
  }

  fs::path dir_;
};

float parse_float(std::string_view s) {
  float v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  EXPECT_TRUE(ec == std::errc() && p == s.data() + s.size()) << s;
  return v;
}

TEST_F(SnnCli, ReplayWithTargetsMatchesTheLibraryBitForBit) {
  ASSERT_EQ(run("init --seed 3 --out " + path("W.safetensors")).code, 0);
  const Eigen::MatrixXd ep = write_episode(90);
  const Result r = run(fmt::format("replay --weights {} --obs {} --targets {} --grad-out {} --out {}", path("W.safetensors"),
                                   path("O.csv"), path("Y.csv"), path("G.safetensors"), path("R.csv")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());

  // The library on the same inputs.
  const SnnWeights w = load_weights(path("W.safetensors"));
  EXPECT_TRUE(w.params == SnnParams<float>::pytorch_default(SnnModelConfig{}, 3));
  SnnBptt<float> e(w.model, SnnTrainingConfig{});
  const SnnBptt<float>::ObsSeq obs = ep.topRows(6).cast<float>();
  const SnnBptt<float>::CmdSeq y = ep.bottomRows(3).cast<float>();
  e.forward(w.params, obs);
  SnnParams<float> grad;
  const SnnLoss<float> loss = e.backward(y, grad);

  std::istringstream csv(slurp(path("R.csv")));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "step,spikes,rate,vx,vy,vz");
  Eigen::Index t = 0;
  std::uint64_t total = 0;
  for (; std::getline(csv, line); ++t) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
    ASSERT_EQ(cells.size(), 6U) << line;
    EXPECT_EQ(std::stol(cells[0]), t);
    EXPECT_EQ(static_cast<std::uint32_t>(std::stoul(cells[1])), e.spikes(t));
    EXPECT_EQ(parse_float(cells[2]), static_cast<float>(e.spikes(t)) / 1024.0F);
    for (int j = 0; j < 3; ++j) EXPECT_EQ(parse_float(cells[static_cast<std::size_t>(3 + j)]), e.commands()(j, t)) << "step " << t;
    total += e.spikes(t);
  }
  EXPECT_EQ(t, 90);
  EXPECT_GT(total, 0U);

  const auto losses = nlohmann::json::parse(r.err);
  EXPECT_EQ(losses["loss.total"].get<float>(), loss.total);
  EXPECT_EQ(losses["steps"].get<int>(), 90);

  const std::vector<std::uint8_t> gfile = read_file_bytes(path("G.safetensors"));
  const SafetensorsView g = parse_safetensors(gfile);
  EXPECT_EQ(g.metadata.at("loss.total"), fmt::format("{}", loss.total));
  EXPECT_EQ(g.metadata.at("loss.bc"), fmt::format("{}", loss.bc));
  EXPECT_EQ(g.metadata.at("loss.jerk"), fmt::format("{}", loss.jerk));
  EXPECT_EQ(g.metadata.at("loss.rate"), fmt::format("{}", loss.rate));
  EXPECT_EQ(g.metadata.at("rbar"), fmt::format("{}", loss.rbar));
  EXPECT_EQ(g.tensors.size(), 8U);
  SnnParams<float>::for_each(
      [&](std::string_view name, const auto& want) {
        const auto& info = g.tensors.at(std::string(name));
        const auto bytes = g.bytes_of(info);
        ASSERT_EQ(bytes.size(), static_cast<std::size_t>(want.size()) * 4);
        std::size_t k = 0;
        for (Eigen::Index rr = 0; rr < want.rows(); ++rr) {
          for (Eigen::Index cc = 0; cc < want.cols(); ++cc, ++k) {
            float v;
            std::memcpy(&v, bytes.data() + 4 * k, 4);
            ASSERT_EQ(v, want(rr, cc)) << name << "[" << rr << ", " << cc << "]";
          }
        }
      },
      grad);
  EXPECT_GT(grad.fc2_weight.norm(), 0.0F);
}

TEST_F(SnnCli, ReplayWithoutTargetsWritesTheTableToStdout) {
  ASSERT_EQ(run("init --seed 1 --out " + path("W.safetensors")).code, 0);
  write_episode(12);
  const Result r = run(fmt::format("replay --weights {} --obs {}", path("W.safetensors"), path("O.csv")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.starts_with("step,spikes,rate,vx,vy,vz\n0,"));
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 13);
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST_F(SnnCli, BadInputFailsWithAClearMessage) {
  ASSERT_EQ(run("init --seed 1 --out " + path("W.safetensors")).code, 0);
  write_episode(10);
  write("short.csv", "vx,vy,vz\n0,0,0\n");
  write("badhdr.csv", "q,dx,dy,s,gx\n1,2,3,4,5\n");
  write("cols.csv", "q,dx,dy,s,gx,gy\n1,2,3,4,5,6\n1,2,3,4,5\n");
  write("nan.csv", "q,dx,dy,s,gx,gy\n1,2,3,x4,5,6\n");
  write("junk.safetensors", "not a safetensors file at all");
  const std::string w = path("W.safetensors"), o = path("O.csv");
  struct Case {
    std::string args;
    int code;
    std::string needle;
  };
  const std::vector<Case> cases{
      {"replay --weights " + path("none.safetensors") + " --obs " + o, 1, "none.safetensors: no such file"},
      {"replay --weights " + path("junk.safetensors") + " --obs " + o, 1, "junk.safetensors: header length"},
      {"replay --weights " + w + " --obs " + path("none.csv"), 1, "none.csv: no such file"},
      {"replay --weights " + w + " --obs " + path("badhdr.csv"), 1, "badhdr.csv:1: header is 'q,dx,dy,s,gx', expected 'q,dx,dy,s,gx,gy'"},
      {"replay --weights " + w + " --obs " + path("cols.csv"), 1, "cols.csv:3: 5 columns, expected 6"},
      {"replay --weights " + w + " --obs " + path("nan.csv"), 1, "nan.csv:2: column 's' is not a number ('x4')"},
      {"replay --weights " + w + " --obs " + o + " --targets " + path("short.csv"), 1, "has 1 rows but"},
      {"replay --weights " + w + " --obs " + o + " --grad-out " + path("G.safetensors"), 2, "--grad-out needs --targets"},
      {"replay --obs " + o, 2, "--weights is required"},
      {"", 2, "subcommand"},
  };
  for (const auto& c : cases) {
    const Result r = run(c.args);
    EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.args << "\nstderr: " << r.err;
  }
  EXPECT_FALSE(fs::exists(path("G.safetensors")));
}

TEST_F(SnnCli, ConfigMustAgreeWithTheWeights) {
  // Weights of the code's default model, whatever the deploy config holds; the replay config
  // differs from it in v_th only.
  write("defaults.yaml", "model:\n  v_th: 0.3\n");
  ASSERT_EQ(run("init --seed 1 --config " + path("defaults.yaml") + " --out " + path("W.safetensors")).code, 0);
  write_episode(10);
  write("snn.yaml", "model:\n  v_th: 0.5\n");
  const Result r = run(fmt::format("replay --weights {} --obs {} --config {}", path("W.safetensors"), path("O.csv"), path("snn.yaml")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("v_th: 0.5 vs 0.3"), std::string::npos) << r.err;
  write("typo.yaml", "model:\n  v_thresh: 0.5\n");
  const Result t = run(fmt::format("replay --weights {} --obs {} --config {}", path("W.safetensors"), path("O.csv"), path("typo.yaml")));
  EXPECT_EQ(t.code, 2);
  EXPECT_NE(t.err.find("unknown key 'model.v_thresh'"), std::string::npos) << t.err;
}

}  // namespace
}  // namespace spikeservo::snn
