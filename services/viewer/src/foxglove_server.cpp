// Compiled as C++17: websocketpp 0.8.2's headers do not compile as C++20.
#define ASIO_STANDALONE
#include "spikeservo/viewer/foxglove_server.hpp"

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace spikeservo::viewer {
namespace {

using Server = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;
using json = nlohmann::json;

constexpr std::size_t kMaxChannels = 1024;
constexpr std::uint8_t kMessageDataOpcode = 1;        // server binary op: MESSAGE_DATA
constexpr std::uint8_t kClientMessageDataOpcode = 1;  // client binary op: MESSAGE_DATA

struct ClientChannel {
  std::string topic;
  std::string encoding;
  std::string schema_name;
};

struct Client {
  ClientId id = 0;
  Hdl hdl;
  ChannelId advertised = 0;  // channels 1..advertised have been advertised to it
  std::map<std::uint32_t, ChannelId> subscriptions;  // subscription id -> channel
  std::map<std::uint32_t, ClientChannel> published;  // the client's advertised channels
};

json channel_json(ChannelId id, const FoxgloveChannel& c) {
  return {{"id", id},
          {"topic", c.topic},
          {"encoding", c.encoding},
          {"schemaName", c.schema_name},
          {"schema", c.schema},
          {"schemaEncoding", c.schema_encoding}};
}

}  // namespace

class FoxgloveServer::Impl {
 public:
  Impl(FoxgloveServerOptions options, OnClientMessage on_message)
      : options_(std::move(options)), on_message_(std::move(on_message)), sub_counts_(new std::atomic<std::uint32_t>[kMaxChannels]) {
    for (std::size_t i = 0; i < kMaxChannels; ++i) sub_counts_[i] = 0;
    server_.clear_access_channels(websocketpp::log::alevel::all);
    server_.clear_error_channels(websocketpp::log::elevel::all);
    server_.init_asio();
    server_.set_reuse_addr(true);
    server_.set_max_message_size(options_.max_incoming_bytes);
    server_.set_validate_handler([this](Hdl h) { return validate(h); });
    server_.set_open_handler([this](Hdl h) { on_open(h); });
    server_.set_close_handler([this](Hdl h) { on_close(h); });
    server_.set_fail_handler([](Hdl) {});
    server_.set_message_handler([this](Hdl h, Server::message_ptr m) { handle_message(h, m); });
    websocketpp::lib::error_code ec;
    const auto address = asio::ip::make_address(options_.address, ec);
    if (ec) throw std::runtime_error("viewer: '" + options_.address + "' is not an IP address");
    server_.listen(asio::ip::tcp::endpoint(address, options_.port), ec);
    if (ec) {
      throw std::runtime_error("viewer: cannot listen on " + options_.address + ":" + std::to_string(options_.port) +
                               ": " + ec.message());
    }
    server_.start_accept(ec);
    if (ec) throw std::runtime_error("viewer: cannot accept connections: " + ec.message());
    const auto local = server_.get_local_endpoint(ec);
    port_ = ec ? options_.port : local.port();
    thread_ = std::thread([this] {
      try {
        server_.run();
      } catch (const std::exception& e) {
        spdlog::error("viewer: WebSocket server stopped: {}", e.what());
      }
    });
  }

  ~Impl() {
    asio::post(server_.get_io_service(), [this] {
      websocketpp::lib::error_code ec;
      server_.stop_listening(ec);
      for (auto& [id, c] : clients_) server_.close(c.hdl, websocketpp::close::status::going_away, "viewer stopping", ec);
    });
    // Closing handshakes get a moment; a client that does not answer is cut off.
    asio::post(server_.get_io_service(), [this] {
      if (clients_.empty()) {
        server_.stop();
        return;
      }
      close_timer_ = server_.set_timer(500, [this](const websocketpp::lib::error_code&) { server_.stop(); });
    });
    if (thread_.joinable()) thread_.join();
  }

  [[nodiscard]] std::uint16_t port() const { return port_; }

  ChannelId add_channel(FoxgloveChannel channel) {
    ChannelId id = 0;
    {
      std::lock_guard<std::mutex> lock(channels_mutex_);
      if (channels_.size() >= kMaxChannels) throw std::length_error("viewer: too many channels");
      id = static_cast<ChannelId>(channels_.size() + 1);  // ids start at 1
      channels_.push_back(std::move(channel));
    }
    asio::post(server_.get_io_service(), [this, id] {
      json msg = {{"op", "advertise"}, {"channels", json::array({channel_json(id, channel_at(id))})}};
      const std::string text = msg.dump();
      for (auto& [cid, c] : clients_) {
        if (c.advertised >= id) continue;  // it connected after the channel was added: it has it
        send_text(c, text);
        c.advertised = id;
      }
    });
    return id;
  }

  [[nodiscard]] bool has_subscribers(ChannelId id) const {
    return id >= 1 && id <= kMaxChannels && sub_counts_[id - 1].load(std::memory_order_relaxed) > 0;
  }

  void publish(ChannelId id, std::uint64_t timestamp_ns, std::string payload) {
    if (!has_subscribers(id)) return;
    // The server thread's queue is bounded too: past the bound a message is dropped here.
    const std::size_t size = payload.size();
    if (queued_bytes_.fetch_add(size) + size > kMaxQueuedBytes) {
      queued_bytes_ -= size;
      ++frames_dropped_;
      return;
    }
    auto data = std::make_shared<std::string>(std::move(payload));
    asio::post(server_.get_io_service(), [this, id, timestamp_ns, data] {
      deliver(id, timestamp_ns, *data);
      queued_bytes_ -= data->size();
    });
  }

  void send_status(ClientId client, StatusLevel level, std::string message) {
    asio::post(server_.get_io_service(), [this, client, level, message = std::move(message)] {
      if (auto it = clients_.find(client); it != clients_.end()) status(it->second, level, message);
    });
  }

  [[nodiscard]] FoxgloveServerStats stats() const {
    FoxgloveServerStats s;
    s.frames_sent = frames_sent_.load();
    s.frames_dropped = frames_dropped_.load();
    s.clients_seen = clients_seen_.load();
    s.clients_now = clients_now_.load();
    return s;
  }

 private:
  FoxgloveChannel channel_at(ChannelId id) const {
    std::lock_guard<std::mutex> lock(channels_mutex_);
    return channels_.at(id - 1);
  }

  bool validate(Hdl h) {
    auto con = server_.get_con_from_hdl(h);
    const auto& wanted = con->get_requested_subprotocols();
    if (std::find(wanted.begin(), wanted.end(), kFoxgloveSubprotocol) == wanted.end()) {
      spdlog::warn("viewer: refused a client that did not ask for the {} subprotocol", kFoxgloveSubprotocol);
      return false;
    }
    con->select_subprotocol(kFoxgloveSubprotocol);
    return true;
  }

  void on_open(Hdl h) {
    Client c;
    c.id = next_client_++;
    c.hdl = h;
    auto [it, inserted] = clients_.emplace(c.id, std::move(c));
    by_hdl_[h] = it->first;
    ++clients_seen_;
    clients_now_ = clients_.size();
    json info = {{"op", "serverInfo"},
                 {"name", options_.name},
                 {"capabilities", options_.client_publish ? json::array({"clientPublish"}) : json::array()},
                 {"supportedEncodings", json::array({"json"})},
                 {"metadata", json::object()},
                 {"sessionId", std::to_string(session_id_)}};
    send_text(it->second, info.dump());
    json channels = json::array();
    {
      std::lock_guard<std::mutex> lock(channels_mutex_);
      for (std::size_t i = 0; i < channels_.size(); ++i) channels.push_back(channel_json(static_cast<ChannelId>(i + 1), channels_[i]));
      it->second.advertised = static_cast<ChannelId>(channels_.size());
    }
    if (!channels.empty()) send_text(it->second, json{{"op", "advertise"}, {"channels", channels}}.dump());
    spdlog::info("viewer: client {} connected ({} now)", it->first, clients_.size());
  }

  void on_close(Hdl h) {
    auto found = by_hdl_.find(h);
    if (found == by_hdl_.end()) return;
    auto it = clients_.find(found->second);
    if (it != clients_.end()) {
      for (const auto& [sub, chan] : it->second.subscriptions) --sub_counts_[chan - 1];
      spdlog::info("viewer: client {} disconnected", it->first);
      clients_.erase(it);
    }
    by_hdl_.erase(found);
    clients_now_ = clients_.size();
  }

  void handle_message(Hdl h, const Server::message_ptr& m) {
    auto found = by_hdl_.find(h);
    if (found == by_hdl_.end()) return;
    Client& c = clients_.at(found->second);
    if (m->get_opcode() == websocketpp::frame::opcode::binary) {
      on_binary(c, m->get_payload());
      return;
    }
    json j;
    try {
      j = json::parse(m->get_payload());
    } catch (const json::exception&) {
      status(c, StatusLevel::Error, "not a JSON message");
      return;
    }
    try {
      const std::string op = j.at("op").get<std::string>();
      if (op == "subscribe") {
        subscribe(c, j.at("subscriptions"));
      } else if (op == "unsubscribe") {
        for (const auto& sub : j.at("subscriptionIds")) unsubscribe(c, sub.get<std::uint32_t>());
      } else if (op == "advertise") {
        advertise_client(c, j.at("channels"));
      } else if (op == "unadvertise") {
        for (const auto& id : j.at("channelIds")) c.published.erase(id.get<std::uint32_t>());
      } else {
        status(c, StatusLevel::Warning, "operation '" + op + "' is not supported by this server");
      }
    } catch (const json::exception& e) {
      status(c, StatusLevel::Error, std::string("malformed message: ") + e.what());
    }
  }

  void subscribe(Client& c, const json& subs) {
    for (const auto& s : subs) {
      const auto sub = s.at("id").get<std::uint32_t>();
      const auto chan = s.at("channelId").get<ChannelId>();
      std::size_t known = 0;
      {
        std::lock_guard<std::mutex> lock(channels_mutex_);
        known = channels_.size();
      }
      if (chan < 1 || chan > known) {
        status(c, StatusLevel::Error, "no channel " + std::to_string(chan));
        continue;
      }
      if (c.subscriptions.count(sub) != 0) {
        status(c, StatusLevel::Error, "subscription id " + std::to_string(sub) + " is already in use");
        continue;
      }
      c.subscriptions[sub] = chan;
      ++sub_counts_[chan - 1];
    }
  }

  void unsubscribe(Client& c, std::uint32_t sub) {
    auto it = c.subscriptions.find(sub);
    if (it == c.subscriptions.end()) return;
    --sub_counts_[it->second - 1];
    c.subscriptions.erase(it);
  }

  void advertise_client(Client& c, const json& channels) {
    if (!options_.client_publish) {
      status(c, StatusLevel::Error,
             "client publishing is disabled on this viewer (start it with --allow-control to let clients switch the "
             "command source)");
      return;
    }
    for (const auto& ch : channels) {
      c.published[ch.at("id").get<std::uint32_t>()] = {ch.at("topic").get<std::string>(), ch.at("encoding").get<std::string>(),
                                                       ch.value("schemaName", std::string())};
    }
  }

  void on_binary(Client& c, const std::string& payload) {
    if (payload.size() < 5 || static_cast<std::uint8_t>(payload[0]) != kClientMessageDataOpcode) {
      status(c, StatusLevel::Error, "unsupported binary client message");
      return;
    }
    std::uint32_t id = 0;
    for (int i = 0; i < 4; ++i) id |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(payload[1 + i])) << (8 * i);
    auto it = c.published.find(id);
    if (it == c.published.end()) {
      status(c, StatusLevel::Error,
             options_.client_publish ? "message on channel " + std::to_string(id) + ", which this client has not advertised"
                                     : "client publishing is disabled on this viewer (start it with --allow-control)");
      return;
    }
    if (on_message_) {
      on_message_(ClientMessage{c.id, it->second.topic, it->second.encoding, it->second.schema_name, payload.substr(5)});
    }
  }

  void deliver(ChannelId id, std::uint64_t timestamp_ns, const std::string& payload) {
    std::string frame;
    for (auto& [cid, c] : clients_) {
      for (const auto& [sub, chan] : c.subscriptions) {
        if (chan != id) continue;
        websocketpp::lib::error_code ec;
        auto con = server_.get_con_from_hdl(c.hdl, ec);
        if (ec) continue;
        if (con->get_buffered_amount() > options_.max_client_backlog_bytes) {
          ++frames_dropped_;  // this client reads slower than we send: it misses frames, nobody waits
          continue;
        }
        frame.resize(13 + payload.size());
        frame[0] = static_cast<char>(kMessageDataOpcode);
        for (int i = 0; i < 4; ++i) frame[1 + i] = static_cast<char>((sub >> (8 * i)) & 0xFFU);
        for (int i = 0; i < 8; ++i) frame[5 + i] = static_cast<char>((timestamp_ns >> (8 * i)) & 0xFFU);
        std::copy(payload.begin(), payload.end(), frame.begin() + 13);
        con->send(frame.data(), frame.size(), websocketpp::frame::opcode::binary);
        ++frames_sent_;
      }
    }
  }

  void send_text(Client& c, const std::string& text) {
    websocketpp::lib::error_code ec;
    server_.send(c.hdl, text, websocketpp::frame::opcode::text, ec);
  }

  void status(Client& c, StatusLevel level, const std::string& message) {
    send_text(c, json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}}.dump());
  }

  FoxgloveServerOptions options_;
  OnClientMessage on_message_;
  Server server_;
  std::uint16_t port_ = 0;
  std::thread thread_;
  Server::timer_ptr close_timer_;
  const std::uint64_t session_id_ =
      static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());

  mutable std::mutex channels_mutex_;
  std::vector<FoxgloveChannel> channels_;
  std::unique_ptr<std::atomic<std::uint32_t>[]> sub_counts_;

  // Touched only on the server's thread.
  std::map<ClientId, Client> clients_;
  std::map<Hdl, ClientId, std::owner_less<Hdl>> by_hdl_;
  ClientId next_client_ = 1;

  static constexpr std::size_t kMaxQueuedBytes = 64U << 20U;  // published, not yet handed to any client
  std::atomic<std::size_t> queued_bytes_{0};
  std::atomic<std::uint64_t> frames_sent_{0};
  std::atomic<std::uint64_t> frames_dropped_{0};
  std::atomic<std::uint64_t> clients_seen_{0};
  std::atomic<std::size_t> clients_now_{0};
};

FoxgloveServer::FoxgloveServer(FoxgloveServerOptions options, OnClientMessage on_message)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(on_message))) {}
FoxgloveServer::~FoxgloveServer() = default;
std::uint16_t FoxgloveServer::port() const { return impl_->port(); }
ChannelId FoxgloveServer::add_channel(FoxgloveChannel channel) { return impl_->add_channel(std::move(channel)); }
bool FoxgloveServer::has_subscribers(ChannelId channel) const { return impl_->has_subscribers(channel); }
void FoxgloveServer::publish(ChannelId channel, std::uint64_t timestamp_ns, std::string payload) {
  impl_->publish(channel, timestamp_ns, std::move(payload));
}
void FoxgloveServer::send_status(ClientId client, StatusLevel level, std::string message) {
  impl_->send_status(client, level, std::move(message));
}
FoxgloveServerStats FoxgloveServer::stats() const { return impl_->stats(); }

}  // namespace spikeservo::viewer
