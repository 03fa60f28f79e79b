#pragma once
// A Foxglove WebSocket protocol server (subprotocol foxglove.websocket.v1) on websocketpp: it
// advertises channels, keeps each client's subscriptions, sends MESSAGE_DATA frames to the
// subscribers of a channel, and hands client-published messages (the clientPublish capability) to
// a callback. The WebSocket framing is websocketpp's; this class only writes the protocol's JSON
// operations and its binary MESSAGE_DATA header.
//
// Nothing here blocks the caller: publish() queues the frame for the server's own thread (up to
// 64 MiB queued; beyond, it is dropped), and a client whose unsent bytes exceed the options' bound
// misses frames (counted) instead of making the caller wait. Built as C++17 (websocketpp 0.8 does not compile as C++20), so this header
// names no websocketpp type.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace spikeservo::viewer {

inline constexpr const char* kFoxgloveSubprotocol = "foxglove.websocket.v1";

using ChannelId = std::uint32_t;
using ClientId = std::uint64_t;

// One advertised channel: a topic and how its messages are encoded.
struct FoxgloveChannel {
  std::string topic;            // e.g. "/spikeservo/state"
  std::string encoding;         // "json"
  std::string schema_name;      // e.g. "spikeservo.msg.State", "foxglove.SceneUpdate"
  std::string schema;           // the schema text (a JSON Schema for "json")
  std::string schema_encoding;  // "jsonschema"
};

// A message a client published on a channel it advertised.
struct ClientMessage {
  ClientId client = 0;
  std::string topic;
  std::string encoding;
  std::string schema_name;
  std::string payload;
};

enum class StatusLevel : std::uint8_t { Info = 0, Warning = 1, Error = 2 };

struct FoxgloveServerOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 8765;  // 0: any free port (see FoxgloveServer::port())
  std::string name = "spikeservo_viewer";
  bool client_publish = false;  // advertise the clientPublish capability
  std::size_t max_client_backlog_bytes = 4U << 20U;  // a client with more unsent bytes misses frames
  std::size_t max_incoming_bytes = 1U << 20U;        // a larger client message closes its connection
};

struct FoxgloveServerStats {
  std::uint64_t frames_sent = 0;     // MESSAGE_DATA frames queued to clients
  std::uint64_t frames_dropped = 0;  // frames a slow client missed
  std::uint64_t clients_seen = 0;    // connections accepted since start
  std::size_t clients_now = 0;
};

// Where the viewer's messages go: the server, or a test's recorder.
class MessageSink {
 public:
  virtual ~MessageSink() = default;
  virtual ChannelId add_channel(FoxgloveChannel channel) = 0;
  [[nodiscard]] virtual bool has_subscribers(ChannelId channel) const = 0;
  virtual void publish(ChannelId channel, std::uint64_t timestamp_ns, std::string payload) = 0;
};

class FoxgloveServer final : public MessageSink {
 public:
  // Called on the server's thread for every message a client publishes on a channel it advertised.
  using OnClientMessage = std::function<void(const ClientMessage&)>;

  // Listens at once; throws std::runtime_error naming the address when it cannot.
  FoxgloveServer(FoxgloveServerOptions options, OnClientMessage on_message);
  ~FoxgloveServer() override;  // closes every connection and joins the server's thread
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  [[nodiscard]] std::uint16_t port() const;
  // Thread-safe. Advertised to the clients connected now and to every later one.
  ChannelId add_channel(FoxgloveChannel channel) override;
  // Thread-safe and cheap: whether any client is subscribed (so that an unwatched message need
  // not be encoded at all).
  [[nodiscard]] bool has_subscribers(ChannelId channel) const override;
  // Thread-safe, never blocks: one MESSAGE_DATA frame to each subscriber of `channel`.
  void publish(ChannelId channel, std::uint64_t timestamp_ns, std::string payload) override;
  // Thread-safe: a status message to one client.
  void send_status(ClientId client, StatusLevel level, std::string message);
  [[nodiscard]] FoxgloveServerStats stats() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spikeservo::viewer
