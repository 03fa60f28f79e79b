#include "spikeservo/viewer/viewer_hub.hpp"

#include "spikeservo/common/paths.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <map>
#include <set>

namespace spikeservo::viewer {
namespace {

// Records what the hub sends; every channel is subscribed unless told otherwise.
class RecordingSink final : public MessageSink {
 public:
  ChannelId add_channel(FoxgloveChannel c) override {
    channels.push_back(std::move(c));
    return static_cast<ChannelId>(channels.size());
  }
  [[nodiscard]] bool has_subscribers(ChannelId id) const override { return unsubscribed.count(id) == 0; }
  void publish(ChannelId id, std::uint64_t ts, std::string payload) override { sent.push_back({id, ts, std::move(payload)}); }

  [[nodiscard]] ChannelId id_of(const std::string& topic) const {
    for (std::size_t i = 0; i < channels.size(); ++i) {
      if (channels[i].topic == topic) return static_cast<ChannelId>(i + 1);
    }
    return 0;
  }
  [[nodiscard]] std::vector<nlohmann::json> on(const std::string& topic) const {
    std::vector<nlohmann::json> out;
    for (const auto& s : sent) {
      if (s.channel == id_of(topic)) out.push_back(nlohmann::json::parse(s.payload));
    }
    return out;
  }

  struct Sent {
    ChannelId channel;
    std::uint64_t ts;
    std::string payload;
  };
  std::vector<FoxgloveChannel> channels;
  std::set<ChannelId> unsubscribed;
  std::vector<Sent> sent;
};

ViewerTopicNames names() {
  return {"spikeservo/state",          "spikeservo/command",       "spikeservo/features",
          "spikeservo/snn_telemetry",  "spikeservo/episode_status", "spikeservo/source_switch",
          "spikeservo/camera_image",   "spikeservo/node_status",    "spikeservo/source_select"};
}

VehicleState state(std::uint32_t episode, std::uint32_t step, double x) {
  VehicleState s;
  s.episode_id = episode;
  s.step = step;
  s.body.p_W = {x, 0.1, 0.8};
  return s;
}

constexpr std::uint64_t kMs = 1000000;

TEST(ViewerHubTest, EachNamespaceGetsOneChannelPerTopicWithAJsonSchema) {
  RecordingSink sink;
  ViewerHub hub(ViewerConfig{}, WorldConfig{}, names(), sink);
  EXPECT_TRUE(hub.add_namespace(""));
  EXPECT_TRUE(hub.add_namespace("w1"));
  EXPECT_FALSE(hub.add_namespace("w1")) << "a namespace is advertised once";
  std::set<std::string> topics;
  for (const auto& c : sink.channels) {
    topics.insert(c.topic);
    EXPECT_EQ(c.encoding, "json");
    EXPECT_EQ(c.schema_encoding, "jsonschema");
    const auto schema = nlohmann::json::parse(c.schema);
    EXPECT_EQ(schema["type"], "object") << c.topic;
    EXPECT_EQ(schema["title"], c.schema_name);
  }
  for (const char* t : {"/spikeservo/state", "/spikeservo/command", "/spikeservo/features", "/spikeservo/snn_telemetry",
                        "/spikeservo/episode_status", "/spikeservo/source_switch", "/spikeservo/camera_image",
                        "/spikeservo/scene", "/spikeservo/tf", "/spikeservo/node_status", "/w1/spikeservo/state",
                        "/w1/spikeservo/camera_image", "/w1/spikeservo/scene", "/w1/spikeservo/tf"}) {
    EXPECT_EQ(topics.count(t), 1U) << t;
  }
  EXPECT_EQ(topics.count("/w1/spikeservo/node_status"), 0U) << "node status is global";
  EXPECT_EQ(sink.channels[sink.id_of("/spikeservo/camera_image") - 1].schema_name, "foxglove.CompressedImage");
  EXPECT_EQ(sink.channels[sink.id_of("/spikeservo/scene") - 1].schema_name, "foxglove.SceneUpdate");
  EXPECT_EQ(sink.channels[sink.id_of("/spikeservo/tf") - 1].schema_name, "foxglove.FrameTransform");
  const auto state_schema = nlohmann::json::parse(sink.channels[sink.id_of("/spikeservo/state") - 1].schema);
  EXPECT_EQ(state_schema["properties"]["p_W"]["type"], "array");
  EXPECT_EQ(state_schema["properties"]["p_W"]["items"]["type"], "number");
  EXPECT_EQ(state_schema["properties"]["step"]["type"], "integer");
  EXPECT_EQ(state_schema["properties"]["terminal"]["type"], "boolean");
}

TEST(ViewerHubTest, PerStepTopicsAreThinnedToTheStreamRateButFirstAndTerminalStatesAlwaysGo) {
  RecordingSink sink;
  ViewerConfig cfg;
  cfg.stream_rate_hz = 10;  // one per 100 ms
  ViewerHub hub(cfg, WorldConfig{}, names(), sink);
  hub.add_namespace("");
  for (std::uint32_t k = 0; k < 100; ++k) hub.on_state("", state(3, k, 0.01 * k), 1000 * kMs + k * 2 * kMs);  // 500 Hz
  VehicleState last = state(3, 100, 1.0);
  last.terminal = true;
  hub.on_state("", last, 1000 * kMs + 201 * kMs);
  const auto sent = sink.on("/spikeservo/state");
  ASSERT_GE(sent.size(), 3U);
  EXPECT_LE(sent.size(), 5U) << "200 ms at 10 Hz, plus the first and the terminal State";
  EXPECT_EQ(sent.front()["step"], 0);
  EXPECT_EQ(sent.back()["terminal"], true);
  EXPECT_EQ(sent.back()["p_W"][0].get<double>(), 1.0);
  for (std::uint32_t k = 0; k < 50; ++k) {
    VelocityCommand c;
    c.step = k;
    for (CommandSource src : {CommandSource::Expert, CommandSource::Snn}) {
      c.source = src;
      hub.on_command("", c, 2000 * kMs + k * kMs);
    }
  }
  const auto commands = sink.on("/spikeservo/command");
  ASSERT_EQ(commands.size(), 2U) << "50 ms of commands at 10 Hz, per source";
  EXPECT_EQ(commands[0]["source"], "expert");
  EXPECT_EQ(commands[1]["source"], "snn") << "each source is thinned on its own, so both can be plotted";
}

TEST(ViewerHubTest, NothingIsEncodedForAChannelNobodySubscribedTo) {
  RecordingSink sink;
  ViewerHub hub(ViewerConfig{}, WorldConfig{}, names(), sink);
  hub.add_namespace("");
  sink.unsubscribed.insert(sink.id_of("/spikeservo/state"));
  sink.unsubscribed.insert(sink.id_of("/spikeservo/camera_image"));
  hub.on_state("", state(1, 0, 0.0), kMs);
  EXPECT_TRUE(sink.on("/spikeservo/state").empty());
  EXPECT_FALSE(sink.on("/spikeservo/scene").empty()) << "the scene is subscribed";
  EXPECT_FALSE(hub.image_due("", kMs)) << "no image subscriber: the node need not encode one";
}

TEST(ViewerHubTest, ImagesAreDecimatedToTheImageRate) {
  RecordingSink sink;
  ViewerConfig cfg;
  cfg.image_rate_hz = 10;
  ViewerHub hub(cfg, WorldConfig{}, names(), sink);
  hub.add_namespace("w2");
  const std::vector<std::uint8_t> jpeg{0xFF, 0xD8, 0xFF, 0xD9};
  int offered = 0;
  for (std::uint64_t t = 0; t < 1000 * kMs; t += 20 * kMs) {  // 50 Hz for 1 s
    if (hub.image_due("w2", t + kMs)) hub.on_camera_jpeg("w2", jpeg, t + kMs);
    ++offered;
  }
  const auto sent = sink.on("/w2/spikeservo/camera_image");
  EXPECT_EQ(offered, 50);
  EXPECT_EQ(sent.size(), 10U);
  EXPECT_EQ(sent[0]["format"], "jpeg");
  EXPECT_EQ(sent[0]["frame_id"], "w2/camera");
  EXPECT_EQ(sent[0]["data"], "/9j/2Q==") << "base64 of the JPEG bytes";
}

TEST(ViewerHubTest, TheSceneDrawsBoardMarkerTargetVehicleAndThePathOfTheCurrentEpisode) {
  RecordingSink sink;
  ViewerConfig cfg;
  cfg.trajectory_spacing_m = 0.05;
  cfg.max_trajectory_points = 8;
  WorldConfig world;
  ViewerHub hub(cfg, world, names(), sink);
  hub.add_namespace("");
  for (std::uint32_t k = 0; k < 10; ++k) hub.on_state("", state(5, k, 0.01 * k), k * kMs);
  EXPECT_EQ(hub.trajectory("").size(), 2U) << "points closer than the spacing are skipped";
  for (std::uint32_t k = 0; k < 30; ++k) hub.on_state("", state(5, 10 + k, 0.1 + 0.1 * k), (20 + k) * kMs);
  EXPECT_LE(hub.trajectory("").size(), 8U) << "thinned to the bound";
  EXPECT_DOUBLE_EQ(hub.trajectory("").back().x(), 0.1 + 0.1 * 29) << "the newest point is kept";
  EXPECT_DOUBLE_EQ(hub.trajectory("").front().x(), 0.0) << "and the first";
  hub.on_state("", state(5, 0, 0.5), 90 * kMs);
  EXPECT_EQ(hub.trajectory("").size(), 1U) << "step 0 again: a new flight under a reused id";
  hub.on_state("", state(6, 0, -1.0), 100 * kMs);
  ASSERT_EQ(hub.trajectory("").size(), 1U) << "a new episode starts a new path";
  const auto scenes = sink.on("/spikeservo/scene");
  ASSERT_FALSE(scenes.empty());
  const auto& entities = scenes.back()["entities"];
  ASSERT_EQ(entities.size(), 3U);
  const auto& fixed = entities[0];
  ASSERT_EQ(fixed["cubes"].size(), 2U);  // board, marker
  EXPECT_NEAR(fixed["cubes"][0]["size"]["y"].get<double>(), world.marker.board_side_m(), 1e-12);
  EXPECT_NEAR(fixed["cubes"][1]["size"]["z"].get<double>(), world.marker.side_m, 1e-12);
  EXPECT_NEAR(fixed["spheres"][0]["pose"]["position"]["x"].get<double>(), world.task.target_W.x(), 1e-12);
  EXPECT_EQ(fixed["texts"][0]["text"], "p*");
  EXPECT_NEAR(entities[1]["cubes"][0]["pose"]["position"]["x"].get<double>(), -1.0, 1e-12) << "the vehicle";
  EXPECT_EQ(entities[2]["lines"][0]["points"].size(), 1U) << "the path";
  const auto tf = sink.on("/spikeservo/tf");
  ASSERT_FALSE(tf.empty());
  EXPECT_EQ(tf.back()["parent_frame_id"], "world");
  EXPECT_EQ(tf.back()["child_frame_id"], "base_link");
  EXPECT_NEAR(tf.back()["translation"]["x"].get<double>(), -1.0, 1e-12);
}

TEST(ViewerHubTest, AClientSourceSelectIsParsedOrRefusedWithAReason) {
  const auto ok = parse_source_select(R"({"source": "snn"})");
  ASSERT_TRUE(std::holds_alternative<SourceSelect>(ok));
  EXPECT_EQ(std::get<SourceSelect>(ok).source, CommandSource::Snn);
  EXPECT_EQ(std::get<SourceSelect>(ok).effective_step, SourceSelect::kNextStep);
  const auto scheduled = parse_source_select(R"({"source": 1, "effective_step": 150, "episode_id": 7})");
  ASSERT_TRUE(std::holds_alternative<SourceSelect>(scheduled));
  EXPECT_EQ(std::get<SourceSelect>(scheduled).source, CommandSource::Expert);
  EXPECT_EQ(std::get<SourceSelect>(scheduled).effective_step, 150);
  EXPECT_EQ(std::get<SourceSelect>(scheduled).episode_id, 7U);
  for (const char* bad : {"not json", "[]", R"({"source": "none"})", R"({"source": 0})", R"({"source": "pilot"})",
                          R"({"source": "snn", "effective_step": -2})", R"({"source": "snn", "episode_id": -1})",
                          R"({"source": "snn", "speed": 2})"}) {
    const auto r = parse_source_select(bad);
    ASSERT_TRUE(std::holds_alternative<std::string>(r)) << bad;
    EXPECT_FALSE(std::get<std::string>(r).empty());
  }
}

TEST(ViewerHubTest, EveryTopicTheFoxgloveLayoutNamesIsAChannelTheViewerAdvertises) {
  RecordingSink sink;
  ViewerHub hub(ViewerConfig{}, WorldConfig{}, names(), sink);
  hub.add_namespace("");
  std::set<std::string> advertised;
  for (const auto& c : sink.channels) advertised.insert(c.topic);
  advertised.insert("/spikeservo/source_select");  // the one a client publishes on
  std::ifstream in(config_dir().parent_path() / "foxglove" / "layout.json");
  ASSERT_TRUE(in) << "deploy/foxglove/layout.json";
  const auto layout = nlohmann::json::parse(in);
  int named = 0;
  // Any string naming a /spikeservo/ topic, up to a message-path filter or field.
  const std::function<void(const nlohmann::json&)> visit = [&](const nlohmann::json& j) {
    if (j.is_object() || j.is_array()) {
      for (const auto& v : j) visit(v);
      for (const auto& [k, v] : j.items()) {
        if (j.is_object() && k.rfind("/spikeservo/", 0) == 0) {
          EXPECT_EQ(advertised.count(k), 1U) << k;
          ++named;
        }
      }
    } else if (j.is_string() && j.get<std::string>().rfind("/spikeservo/", 0) == 0) {
      std::string t = j.get<std::string>();
      t = t.substr(0, t.find_first_of("{."));
      EXPECT_EQ(advertised.count(t), 1U) << j.get<std::string>();
      ++named;
    }
  };
  visit(layout);
  EXPECT_GE(named, 8) << "the 3-D scene and transform, camera, command plots, spike rate, buttons, switches";
}

}  // namespace
}  // namespace spikeservo::viewer
