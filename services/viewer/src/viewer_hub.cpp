#include "spikeservo/viewer/viewer_hub.hpp"

#include "spikeservo/common/domain_json.hpp"

#include <Eigen/Geometry>
#include <websocketpp/base64/base64.hpp>

#include <cmath>
#include <stdexcept>

namespace spikeservo::viewer {
namespace {

using oj = nlohmann::ordered_json;

std::uint64_t period_ns(double rate_hz) { return rate_hz > 0.0 ? static_cast<std::uint64_t>(1e9 / rate_hz) : 0; }

oj time_json(std::uint64_t ns) { return {{"sec", ns / 1000000000ULL}, {"nsec", ns % 1000000000ULL}}; }
oj vec_json(const Eigen::Vector3d& v) { return {{"x", v.x()}, {"y", v.y()}, {"z", v.z()}}; }
oj quat_json(const Eigen::Quaterniond& q) { return {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}; }
oj pose_json(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  return {{"position", vec_json(p)}, {"orientation", quat_json(q)}};
}
oj color_json(double r, double g, double b, double a) { return {{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }

oj entity(std::string id, std::uint64_t now_ns) {
  oj e;
  e["timestamp"] = time_json(now_ns);
  e["frame_id"] = "world";
  e["id"] = std::move(id);
  e["lifetime"] = {{"sec", 0}, {"nsec", 0}};  // until replaced
  e["frame_locked"] = false;
  e["metadata"] = oj::array();
  for (const char* k : {"arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"}) e[k] = oj::array();
  return e;
}

oj cube(const Eigen::Vector3d& p, const Eigen::Quaterniond& q, const Eigen::Vector3d& size, const oj& color) {
  return {{"pose", pose_json(p, q)}, {"size", vec_json(size)}, {"color", color}};
}

// The board's frame: x along the printed face's normal, z along the marker's top edge.
Eigen::Quaterniond board_rotation(const MarkerConfig& m) {
  const Eigen::Vector3d x = m.normal_W.normalized();
  Eigen::Vector3d z = (m.up_W - m.up_W.dot(x) * x).normalized();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return Eigen::Quaterniond(r).normalized();
}

std::string frame_name(std::string_view ns, std::string_view frame) {
  return ns.empty() ? std::string(frame) : std::string(ns) + "/" + std::string(frame);
}

oj example_scene() {
  oj s;
  s["deletions"] = oj::array();
  oj e = entity("id", 0);
  e["cubes"].push_back(cube(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity(), Eigen::Vector3d::Ones(),
                            color_json(1, 1, 1, 1)));
  e["spheres"].push_back(cube(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity(), Eigen::Vector3d::Ones(),
                              color_json(1, 1, 1, 1)));
  e["lines"].push_back({{"type", 0},
                        {"pose", pose_json(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity())},
                        {"thickness", 0.01},
                        {"scale_invariant", false},
                        {"points", oj::array({vec_json(Eigen::Vector3d::Zero())})},
                        {"color", color_json(1, 1, 1, 1)},
                        {"colors", oj::array()},
                        {"indices", oj::array()}});
  e["texts"].push_back({{"pose", pose_json(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity())},
                        {"billboard", true},
                        {"font_size", 0.1},
                        {"scale_invariant", false},
                        {"color", color_json(1, 1, 1, 1)},
                        {"text", "p*"}});
  s["entities"] = oj::array({e});
  return s;
}

oj example_transform() {
  return {{"timestamp", time_json(0)},
          {"parent_frame_id", "world"},
          {"child_frame_id", "base_link"},
          {"translation", vec_json(Eigen::Vector3d::Zero())},
          {"rotation", quat_json(Eigen::Quaterniond::Identity())}};
}

oj example_image() { return {{"timestamp", time_json(0)}, {"frame_id", "camera"}, {"data", ""}, {"format", "jpeg"}}; }

}  // namespace

std::string channel_topic(std::string_view ns, std::string_view name) {
  std::string t = "/";
  if (!ns.empty()) {
    t += ns;
    t += '/';
  }
  t += name;
  return t;
}

oj json_schema_of(const oj& example, std::string_view title) {
  const auto type_of = [](const oj& v) -> oj {
    if (v.is_boolean()) return {{"type", "boolean"}};
    if (v.is_number_integer()) return {{"type", "integer"}};
    if (v.is_number()) return {{"type", "number"}};
    if (v.is_string()) return {{"type", "string"}};
    return {};
  };
  const std::function<oj(const oj&)> describe = [&](const oj& v) -> oj {
    if (v.is_object()) {
      oj props = oj::object();
      for (const auto& [k, x] : v.items()) props[k] = describe(x);
      return {{"type", "object"}, {"properties", props}};
    }
    if (v.is_array()) {
      oj a = {{"type", "array"}};
      if (!v.empty()) a["items"] = describe(v.front());
      return a;
    }
    return type_of(v);
  };
  oj schema = {{"$schema", "https://json-schema.org/draft/2020-12/schema"}, {"title", std::string(title)}};
  const oj described = describe(example);  // items() only views it: keep it alive through the loop
  for (const auto& [k, x] : described.items()) schema[k] = x;
  return schema;
}

ViewerHub::ViewerHub(const ViewerConfig& config, const WorldConfig& world, ViewerTopicNames names, MessageSink& sink)
    : config_(config),
      world_(world),
      names_(std::move(names)),
      sink_(sink),
      stream_period_ns_(period_ns(config.stream_rate_hz)),
      scene_period_ns_(period_ns(config.scene_rate_hz)),
      image_period_ns_(period_ns(config.image_rate_hz)) {
  node_status_ = channel("", names_.node_status, "spikeservo.msg.NodeStatus", node_report_json(NodeReport{}));
}

ChannelId ViewerHub::channel(std::string_view ns, std::string_view name, std::string_view schema_name, const oj& example) {
  return sink_.add_channel(
      {channel_topic(ns, name), "json", std::string(schema_name), json_schema_of(example, schema_name).dump(), "jsonschema"});
}

bool ViewerHub::add_namespace(const std::string& ns) {
  if (has_namespace(ns)) return false;
  Space sp;
  VehicleState state;
  sp.ch.state = channel(ns, names_.state, "spikeservo.msg.State", state_json(state));
  sp.ch.command = channel(ns, names_.command, "spikeservo.msg.Command", command_json({}));
  sp.ch.features = channel(ns, names_.features, "spikeservo.msg.Features", features_json({}));
  sp.ch.telemetry = channel(ns, names_.snn_telemetry, "spikeservo.msg.SnnTelemetry", telemetry_json({}));
  sp.ch.episode_status = channel(ns, names_.episode_status, "spikeservo.msg.EpisodeStatus", episode_status_json({}));
  sp.ch.source_switch = channel(ns, names_.source_switch, "spikeservo.msg.SourceSwitch", source_switch_json({}));
  if (image_period_ns_ > 0) sp.ch.image = channel(ns, names_.camera_image, "foxglove.CompressedImage", example_image());
  sp.ch.scene = channel(ns, "spikeservo/scene", "foxglove.SceneUpdate", example_scene());
  sp.ch.transform = channel(ns, "spikeservo/tf", "foxglove.FrameTransform", example_transform());
  spaces_.emplace(ns, std::move(sp));
  return true;
}

bool ViewerHub::due(Space& sp, std::uint64_t key, std::uint64_t period, std::uint64_t now_ns, bool force) {
  if (!sink_.has_subscribers(static_cast<ChannelId>(key >> 8U))) return false;
  auto it = sp.last_sent_ns.find(key);
  if (!force && it != sp.last_sent_ns.end() && now_ns - it->second < period) return false;
  sp.last_sent_ns[key] = now_ns;
  return true;
}

void ViewerHub::send(ChannelId ch, std::uint64_t now_ns, const oj& payload) { sink_.publish(ch, now_ns, payload.dump()); }

void ViewerHub::extend_path(Space& sp, const VehicleState& s) {
  if (s.episode_id != sp.episode_id || (s.step == 0 && !s.terminal)) {  // a new flight, also under a reused id
    sp.episode_id = s.episode_id;
    sp.path.clear();
  }
  if (!sp.path.empty() && (s.body.p_W - sp.path.back()).norm() < config_.trajectory_spacing_m && !s.terminal) return;
  sp.path.push_back(s.body.p_W);
  if (sp.path.size() > static_cast<std::size_t>(config_.max_trajectory_points)) {
    // Thinned to every other point, the first and the newest kept: the path stays whole at half
    // the detail.
    std::vector<Eigen::Vector3d> kept;
    kept.reserve(sp.path.size() / 2 + 2);
    for (std::size_t i = 0; i + 1 < sp.path.size(); i += 2) kept.push_back(sp.path[i]);
    kept.push_back(sp.path.back());
    sp.path = std::move(kept);
  }
}

void ViewerHub::on_state(const std::string& ns, const VehicleState& s, std::uint64_t now_ns) {
  add_namespace(ns);
  Space& sp = spaces_.at(ns);
  extend_path(sp, s);
  sp.last_state = s;
  const bool force = s.step == 0 || s.terminal;
  if (due(sp, rate_key(sp.ch.state), stream_period_ns_, now_ns, force)) send(sp.ch.state, now_ns, state_json(s));
  if (due(sp, rate_key(sp.ch.transform), scene_period_ns_, now_ns, force)) {
    send(sp.ch.transform, now_ns,
         {{"timestamp", time_json(now_ns)},
          {"parent_frame_id", "world"},
          {"child_frame_id", frame_name(ns, "base_link")},
          {"translation", vec_json(s.body.p_W)},
          {"rotation", quat_json(s.body.q_WB)}});
  }
  if (due(sp, rate_key(sp.ch.scene), scene_period_ns_, now_ns, force)) send_scene(ns, sp, now_ns);
}

void ViewerHub::send_scene(const std::string& ns, Space& sp, std::uint64_t now_ns) {
  const MarkerConfig& m = world_.marker;
  const Eigen::Quaterniond r_board = board_rotation(m);
  const Eigen::Vector3d n = m.normal_W.normalized();
  oj fixed = entity(frame_name(ns, "world"), now_ns);
  fixed["cubes"].push_back(cube(m.center_W - n * (m.board_thickness_m / 2.0), r_board,
                                {m.board_thickness_m, m.board_side_m(), m.board_side_m()}, color_json(0.95, 0.95, 0.95, 1)));
  fixed["cubes"].push_back(cube(m.center_W + n * 0.001, r_board, {0.002, m.side_m, m.side_m}, color_json(0.05, 0.05, 0.05, 1)));
  fixed["spheres"].push_back(cube(world_.task.target_W, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Constant(0.04),
                                  color_json(0.1, 0.8, 0.2, 0.9)));
  fixed["texts"].push_back({{"pose", pose_json(world_.task.target_W + Eigen::Vector3d(0, 0, 0.06), Eigen::Quaterniond::Identity())},
                            {"billboard", true},
                            {"font_size", 0.08},
                            {"scale_invariant", false},
                            {"color", color_json(0.1, 0.8, 0.2, 1)},
                            {"text", "p*"}});
  oj vehicle = entity(frame_name(ns, "vehicle"), now_ns);
  if (sp.last_state) {
    const VehicleState& s = *sp.last_state;
    // Crazyflie 2.x: 92 mm motor to motor, about 30 mm tall with the battery.
    vehicle["cubes"].push_back(cube(s.body.p_W, s.body.q_WB, {0.092, 0.092, 0.03},
                                    s.active_source == CommandSource::Snn ? color_json(0.9, 0.4, 0.1, 1)
                                                                          : color_json(0.2, 0.4, 0.9, 1)));
  }
  oj path = entity(frame_name(ns, "path"), now_ns);
  oj points = oj::array();
  for (const auto& p : sp.path) points.push_back(vec_json(p));
  path["lines"].push_back({{"type", 0},
                           {"pose", pose_json(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity())},
                           {"thickness", 0.01},
                           {"scale_invariant", false},
                           {"points", std::move(points)},
                           {"color", color_json(1.0, 0.8, 0.1, 1)},
                           {"colors", oj::array()},
                           {"indices", oj::array()}});
  send(sp.ch.scene, now_ns, {{"deletions", oj::array()}, {"entities", oj::array({fixed, vehicle, path})}});
}

void ViewerHub::on_command(const std::string& ns, const VelocityCommand& c, std::uint64_t now_ns) {
  add_namespace(ns);
  Space& sp = spaces_.at(ns);
  // Thinned per source: the expert and the SNN both answer each State, and both are plotted.
  if (due(sp, rate_key(sp.ch.command, static_cast<std::uint8_t>(c.source)), stream_period_ns_, now_ns, false)) {
    send(sp.ch.command, now_ns, command_json(c));
  }
}

void ViewerHub::on_features(const std::string& ns, const FeatureVector& f, std::uint64_t now_ns) {
  add_namespace(ns);
  Space& sp = spaces_.at(ns);
  if (due(sp, rate_key(sp.ch.features), stream_period_ns_, now_ns, false)) send(sp.ch.features, now_ns, features_json(f));
}

void ViewerHub::on_telemetry(const std::string& ns, const SnnTelemetrySample& t, std::uint64_t now_ns) {
  add_namespace(ns);
  Space& sp = spaces_.at(ns);
  if (due(sp, rate_key(sp.ch.telemetry), stream_period_ns_, now_ns, false)) send(sp.ch.telemetry, now_ns, telemetry_json(t));
}

void ViewerHub::on_episode_status(const std::string& ns, const EpisodeStatus& s, std::uint64_t now_ns) {
  add_namespace(ns);
  Space& sp = spaces_.at(ns);
  if (due(sp, rate_key(sp.ch.episode_status), 0, now_ns, true)) send(sp.ch.episode_status, now_ns, episode_status_json(s));
}

void ViewerHub::on_source_switch(const std::string& ns, const SourceSwitch& s, std::uint64_t now_ns) {
  add_namespace(ns);
  Space& sp = spaces_.at(ns);
  if (due(sp, rate_key(sp.ch.source_switch), 0, now_ns, true)) send(sp.ch.source_switch, now_ns, source_switch_json(s));
}

void ViewerHub::on_node_status(const NodeReport& n, std::uint64_t now_ns) {
  if (sink_.has_subscribers(node_status_)) send(node_status_, now_ns, node_report_json(n));
}

bool ViewerHub::watched(const std::string& ns, Feed feed) const {
  auto it = spaces_.find(ns);
  if (it == spaces_.end()) return false;
  const Channels& c = it->second.ch;
  switch (feed) {
    case Feed::State:
      return sink_.has_subscribers(c.state) || sink_.has_subscribers(c.scene) || sink_.has_subscribers(c.transform);
    case Feed::Command: return sink_.has_subscribers(c.command);
    case Feed::Features: return sink_.has_subscribers(c.features);
    case Feed::Telemetry: return sink_.has_subscribers(c.telemetry);
    case Feed::Image: return image_period_ns_ > 0 && sink_.has_subscribers(c.image);
  }
  return false;
}

bool ViewerHub::image_due(const std::string& ns, std::uint64_t now_ns) const {
  auto it = spaces_.find(ns);
  if (image_period_ns_ == 0 || it == spaces_.end() || !sink_.has_subscribers(it->second.ch.image)) return false;
  auto last = it->second.last_sent_ns.find(rate_key(it->second.ch.image));
  return last == it->second.last_sent_ns.end() || now_ns - last->second >= image_period_ns_;
}

void ViewerHub::on_camera_jpeg(const std::string& ns, std::span<const std::uint8_t> jpeg, std::uint64_t now_ns) {
  if (!image_due(ns, now_ns)) return;
  Space& sp = spaces_.at(ns);
  sp.last_sent_ns[rate_key(sp.ch.image)] = now_ns;
  send(sp.ch.image, now_ns,
       {{"timestamp", time_json(now_ns)},
        {"frame_id", frame_name(ns, "camera")},
        {"data", websocketpp::base64_encode(jpeg.data(), jpeg.size())},
        {"format", "jpeg"}});
}

const std::vector<Eigen::Vector3d>& ViewerHub::trajectory(const std::string& ns) const {
  auto it = spaces_.find(ns);
  if (it == spaces_.end()) throw std::out_of_range("viewer: no namespace '" + ns + "'");
  return it->second.path;
}

std::variant<SourceSelect, std::string> parse_source_select(std::string_view json_text) {
  oj j;
  try {
    j = oj::parse(json_text);
  } catch (const oj::exception&) {
    return std::string("a SourceSelect must be a JSON object, e.g. {\"source\": \"snn\"}");
  }
  if (!j.is_object() || !j.contains("source")) return std::string("a SourceSelect needs \"source\": expert, snn or external");
  SourceSelect s;
  const oj& src = j["source"];
  std::optional<CommandSource> source;
  if (src.is_string()) {
    source = parse_command_source(src.get<std::string>());
  } else if (src.is_number_unsigned() && src.get<std::uint64_t>() <= 255) {
    const auto v = static_cast<std::uint8_t>(src.get<std::uint64_t>());
    if (v >= 1 && v <= 3) source = static_cast<CommandSource>(v);
  }
  if (!source || *source == CommandSource::None) return std::string("\"source\" must be expert, snn or external");
  s.source = *source;
  if (j.contains("effective_step")) {
    if (!j["effective_step"].is_number_integer() || j["effective_step"].get<std::int64_t>() < SourceSelect::kNextStep) {
      return std::string("\"effective_step\" must be -1 (the next step) or a step k >= 0");
    }
    s.effective_step = j["effective_step"].get<std::int64_t>();
  }
  if (j.contains("episode_id")) {
    if (!j["episode_id"].is_number_unsigned() || j["episode_id"].get<std::uint64_t>() > UINT32_MAX) {
      return std::string("\"episode_id\" must be a whole number (0 = the running episode)");
    }
    s.episode_id = static_cast<std::uint32_t>(j["episode_id"].get<std::uint64_t>());
  }
  for (const auto& [k, v] : j.items()) {
    if (k != "source" && k != "effective_step" && k != "episode_id" && k != "requested_by") {
      return "unknown SourceSelect field \"" + k + "\" (source, effective_step, episode_id)";
    }
  }
  return s;
}

}  // namespace spikeservo::viewer
