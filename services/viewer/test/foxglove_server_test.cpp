// Built as C++17, like the server: the client side is websocketpp's own client, and a raw TCP
// socket plays a client that stops reading.
#define ASIO_STANDALONE
#include "spikeservo/viewer/foxglove_server.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

namespace spikeservo::viewer {
namespace {

using namespace std::chrono_literals;
using WsClient = websocketpp::client<websocketpp::config::asio_client>;
using json = nlohmann::json;

FoxgloveServerOptions local_options(bool client_publish = false) {
  FoxgloveServerOptions o;
  o.port = 0;  // any free port
  o.client_publish = client_publish;
  return o;
}

FoxgloveChannel channel(const std::string& topic) { return {topic, "json", "test.Msg", R"({"type":"object"})", "jsonschema"}; }

// A websocketpp client on its own thread; every received message lands in a queue.
class TestClient {
 public:
  explicit TestClient(std::uint16_t port, bool foxglove_subprotocol = true) {
    client_.clear_access_channels(websocketpp::log::alevel::all);
    client_.clear_error_channels(websocketpp::log::elevel::all);
    client_.init_asio();
    client_.set_message_handler([this](websocketpp::connection_hdl, WsClient::message_ptr m) {
      std::lock_guard<std::mutex> lock(mutex_);
      messages_.push_back({m->get_opcode() == websocketpp::frame::opcode::binary, m->get_payload()});
      cv_.notify_all();
    });
    client_.set_open_handler([this](websocketpp::connection_hdl) { set_state(1); });
    client_.set_fail_handler([this](websocketpp::connection_hdl) { set_state(2); });
    client_.set_close_handler([this](websocketpp::connection_hdl) { set_state(2); });
    websocketpp::lib::error_code ec;
    auto con = client_.get_connection("ws://127.0.0.1:" + std::to_string(port), ec);
    if (foxglove_subprotocol) con->add_subprotocol(kFoxgloveSubprotocol);
    hdl_ = con->get_handle();
    client_.connect(con);
    thread_ = std::thread([this] { client_.run(); });
  }
  ~TestClient() {
    websocketpp::lib::error_code ec;
    client_.close(hdl_, websocketpp::close::status::normal, "", ec);
    client_.stop();
    thread_.join();
  }
  // 1 open, 2 failed or closed; 0 when neither happened within the timeout.
  int wait_connected() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, 20s, [&] { return state_ != 0; });
    return state_;
  }
  std::string selected_subprotocol() { return client_.get_con_from_hdl(hdl_)->get_response_header("Sec-WebSocket-Protocol"); }
  void send_text(const json& j) { send_raw(j.dump()); }
  void send_raw(const std::string& text) { client_.send(hdl_, text, websocketpp::frame::opcode::text); }
  void send_binary(const std::string& b) { client_.send(hdl_, b, websocketpp::frame::opcode::binary); }
  // The next message matching `pred`, skipping others; nullopt after 20 s.
  template <class Pred>
  std::optional<std::pair<bool, std::string>> next(Pred pred) {
    std::unique_lock<std::mutex> lock(mutex_);
    std::optional<std::pair<bool, std::string>> found;
    cv_.wait_for(lock, 20s, [&] {
      while (!messages_.empty()) {
        auto m = messages_.front();
        messages_.pop_front();
        if (pred(m)) {
          found = m;
          return true;
        }
      }
      return false;
    });
    return found;
  }
  std::optional<json> next_op(const std::string& op) {
    auto m = next([&](const auto& msg) { return !msg.first && json::parse(msg.second).value("op", "") == op; });
    if (!m) return std::nullopt;
    return json::parse(m->second);
  }
  std::optional<std::string> next_binary() {
    auto m = next([](const auto& msg) { return msg.first; });
    if (!m) return std::nullopt;
    return m->second;
  }

 private:
  void set_state(int s) {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = s;
    cv_.notify_all();
  }
  WsClient client_;
  websocketpp::connection_hdl hdl_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::pair<bool, std::string>> messages_;
  int state_ = 0;
};

std::uint32_t u32(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(b[at + i])) << (8 * i);
  return v;
}
std::uint64_t u64(const std::string& b, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(b[at + i])) << (8 * i);
  return v;
}

// Waits until `pred` holds, polling; false after 20 s.
template <class Pred>
bool eventually(Pred pred) {
  for (auto deadline = std::chrono::steady_clock::now() + 20s; std::chrono::steady_clock::now() < deadline;) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

TEST(FoxgloveServerTest, AClientIsGreetedWithServerInfoAndEveryChannelIncludingOnesAddedLater) {
  FoxgloveServer server(local_options(), nullptr);
  const ChannelId a = server.add_channel(channel("/spikeservo/state"));
  TestClient client(server.port());
  ASSERT_EQ(client.wait_connected(), 1);
  EXPECT_EQ(client.selected_subprotocol(), kFoxgloveSubprotocol);
  const auto info = client.next_op("serverInfo");
  ASSERT_TRUE(info);
  EXPECT_EQ((*info)["name"], "spikeservo_viewer");
  EXPECT_TRUE((*info)["capabilities"].empty()) << "no clientPublish unless enabled";
  const auto adv = client.next_op("advertise");
  ASSERT_TRUE(adv);
  ASSERT_EQ((*adv)["channels"].size(), 1U);
  EXPECT_EQ((*adv)["channels"][0]["id"], a);
  EXPECT_EQ((*adv)["channels"][0]["topic"], "/spikeservo/state");
  EXPECT_EQ((*adv)["channels"][0]["encoding"], "json");
  EXPECT_EQ((*adv)["channels"][0]["schemaName"], "test.Msg");
  EXPECT_EQ((*adv)["channels"][0]["schemaEncoding"], "jsonschema");
  const ChannelId b = server.add_channel(channel("/w1/spikeservo/state"));
  const auto later = client.next_op("advertise");
  ASSERT_TRUE(later);
  EXPECT_EQ((*later)["channels"][0]["id"], b);
  EXPECT_EQ((*later)["channels"][0]["topic"], "/w1/spikeservo/state");
}

TEST(FoxgloveServerTest, OnlySubscribersGetMessageDataFramesWithTheirSubscriptionIdAndTimestamp) {
  FoxgloveServer server(local_options(), nullptr);
  const ChannelId a = server.add_channel(channel("/a"));
  const ChannelId b = server.add_channel(channel("/b"));
  TestClient client(server.port());
  ASSERT_EQ(client.wait_connected(), 1);
  ASSERT_TRUE(client.next_op("advertise"));
  EXPECT_FALSE(server.has_subscribers(a));
  client.send_text({{"op", "subscribe"}, {"subscriptions", {{{"id", 7}, {"channelId", b}}}}});
  ASSERT_TRUE(eventually([&] { return server.has_subscribers(b); }));
  EXPECT_FALSE(server.has_subscribers(a));
  server.publish(a, 1, "{\"not\":\"subscribed\"}");
  server.publish(b, 123456789012345ULL, "{\"x\":1}");
  const auto frame = client.next_binary();
  ASSERT_TRUE(frame);
  ASSERT_EQ(frame->size(), 13U + 7U);
  EXPECT_EQ(static_cast<std::uint8_t>((*frame)[0]), 1U) << "MESSAGE_DATA";
  EXPECT_EQ(u32(*frame, 1), 7U) << "the client's subscription id";
  EXPECT_EQ(u64(*frame, 5), 123456789012345ULL);
  EXPECT_EQ(frame->substr(13), "{\"x\":1}");
  client.send_text({{"op", "unsubscribe"}, {"subscriptionIds", {7}}});
  EXPECT_TRUE(eventually([&] { return !server.has_subscribers(b); }));
}

TEST(FoxgloveServerTest, AConnectionThatDoesNotAskForTheFoxgloveSubprotocolIsRefused) {
  FoxgloveServer server(local_options(), nullptr);
  TestClient client(server.port(), /*foxglove_subprotocol=*/false);
  EXPECT_EQ(client.wait_connected(), 2);
  EXPECT_EQ(server.stats().clients_seen, 0U);
}

TEST(FoxgloveServerTest, ClientPublishingIsRefusedWithAStatusUnlessEnabled) {
  std::mutex m;
  std::vector<ClientMessage> got;
  const auto record = [&](const ClientMessage& msg) {
    std::lock_guard<std::mutex> lock(m);
    got.push_back(msg);
  };
  const std::string data = std::string("\x01\x05\x00\x00\x00", 5) + R"({"source":"snn"})";
  {
    FoxgloveServer server(local_options(false), record);
    TestClient client(server.port());
    ASSERT_EQ(client.wait_connected(), 1);
    client.send_text({{"op", "advertise"},
                      {"channels", {{{"id", 5}, {"topic", "/spikeservo/source_select"}, {"encoding", "json"}, {"schemaName", "s"}}}}});
    const auto refusal = client.next_op("status");
    ASSERT_TRUE(refusal);
    EXPECT_EQ((*refusal)["level"], 2);
    EXPECT_NE((*refusal)["message"].get<std::string>().find("--allow-control"), std::string::npos);
    client.send_binary(data);
    ASSERT_TRUE(client.next_op("status"));
    std::lock_guard<std::mutex> lock(m);
    EXPECT_TRUE(got.empty());
  }
  FoxgloveServer server(local_options(true), record);
  TestClient client(server.port());
  ASSERT_EQ(client.wait_connected(), 1);
  const auto info = client.next_op("serverInfo");
  ASSERT_TRUE(info);
  EXPECT_EQ((*info)["capabilities"], json::array({"clientPublish"}));
  client.send_text({{"op", "advertise"},
                    {"channels", {{{"id", 5}, {"topic", "/spikeservo/source_select"}, {"encoding", "json"}, {"schemaName", "s"}}}}});
  client.send_binary(data);
  ASSERT_TRUE(eventually([&] {
    std::lock_guard<std::mutex> lock(m);
    return !got.empty();
  }));
  std::lock_guard<std::mutex> lock(m);
  EXPECT_EQ(got[0].topic, "/spikeservo/source_select");
  EXPECT_EQ(got[0].encoding, "json");
  EXPECT_EQ(got[0].payload, R"({"source":"snn"})");
}

TEST(FoxgloveServerTest, MalformedAndUnknownOperationsAnswerWithAStatusAndKeepTheConnection) {
  FoxgloveServer server(local_options(), nullptr);
  const ChannelId a = server.add_channel(channel("/a"));
  TestClient client(server.port());
  ASSERT_EQ(client.wait_connected(), 1);
  client.send_raw("{not json");
  const auto not_json = client.next_op("status");
  ASSERT_TRUE(not_json);
  EXPECT_EQ((*not_json)["message"], "not a JSON message");
  client.send_text({{"op", "getParameters"}, {"parameterNames", json::array()}});
  const auto unsupported = client.next_op("status");
  ASSERT_TRUE(unsupported);
  EXPECT_EQ((*unsupported)["level"], 1);
  client.send_text({{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", 99}}}}});
  ASSERT_TRUE(client.next_op("status"));
  client.send_text({{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", a}}}}});
  ASSERT_TRUE(eventually([&] { return server.has_subscribers(a); }));
}

// A client that subscribes and then never reads: its socket buffers fill, it misses frames, and
// publish() keeps returning at once.
TEST(FoxgloveServerTest, AClientThatStopsReadingMissesFramesWhilePublishNeverBlocks) {
  FoxgloveServerOptions o = local_options();
  o.max_client_backlog_bytes = 256U << 10U;
  FoxgloveServer server(o, nullptr);
  const ChannelId a = server.add_channel(channel("/a"));
  asio::io_context io;
  asio::ip::tcp::socket socket(io);
  socket.open(asio::ip::tcp::v4());
  socket.set_option(asio::socket_base::receive_buffer_size(4096));
  socket.connect({asio::ip::make_address("127.0.0.1"), server.port()});
  const std::string upgrade =
      "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
      "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
  asio::write(socket, asio::buffer(upgrade));
  asio::streambuf response;
  asio::read_until(socket, response, "\r\n\r\n");
  // A masked text frame (mask 0, so the payload reads as is) subscribing to the channel.
  const std::string sub = json{{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", a}}}}}.dump();
  ASSERT_LT(sub.size(), 126U);
  std::string frame = {static_cast<char>(0x81), static_cast<char>(0x80 | sub.size()), 0, 0, 0, 0};
  frame += sub;
  asio::write(socket, asio::buffer(frame));
  ASSERT_TRUE(eventually([&] { return server.has_subscribers(a); }));
  const std::string payload(64U << 10U, 'x');
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 400; ++i) server.publish(a, static_cast<std::uint64_t>(i), payload);  // 25 MiB, never read
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(took_s, 5.0) << "publish() must not wait for a client";
  ASSERT_TRUE(eventually([&] { return server.stats().frames_sent + server.stats().frames_dropped == 400U; }));
  EXPECT_GT(server.stats().frames_dropped, 0U);
  EXPECT_LT(server.stats().frames_sent * payload.size(), 8U << 20U) << "the backlog stays bounded";
}

TEST(FoxgloveServerTest, AnAddressThatIsNotAnIpOrAPortInUseIsAClearError) {
  FoxgloveServerOptions bad = local_options();
  bad.address = "localhost:80";
  EXPECT_THROW(FoxgloveServer(bad, nullptr), std::runtime_error);
  FoxgloveServer first(local_options(), nullptr);
  FoxgloveServerOptions same = local_options();
  same.port = first.port();
  try {
    FoxgloveServer second(same, nullptr);
    FAIL() << "two servers on one port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(first.port())), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace spikeservo::viewer
