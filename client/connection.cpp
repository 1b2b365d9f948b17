#include "client/connection.h"

#include <pwd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

namespace pileflow::client {
namespace {

std::string from_environment(const std::string& given, const char* variable, std::string fallback = {}) {
  if (!given.empty()) return given;
  const char* value = std::getenv(variable);
  return value && *value ? std::string(value) : fallback;
}

std::string seconds_text(std::chrono::duration<double> duration) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g s", duration.count());
  return buffer;
}

// A blocking send that a signal interrupts is tried again rather than taken for an error.
void send_uninterrupted(zmq::socket_t& socket, const std::string& bytes) {
  for (;;) {
    try {
      socket.send(zmq::buffer(bytes), zmq::send_flags::none);
      return;
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
    }
  }
}

}  // namespace

std::string local_user_name() {
  if (const char* name = std::getenv("PILEFLOW_USER"); name && *name) return name;
  if (const char* name = std::getenv("USER"); name && *name) return name;
  if (const passwd* entry = ::getpwuid(::getuid()); entry != nullptr) return entry->pw_name;
  return "anonymous";
}

Connection::Connection(ConnectionOptions options) : options_(std::move(options)) {
  options_.endpoint = from_environment(options_.endpoint, "PILEFLOW_ENDPOINT", std::string(protocol::kDefaultEndpoint));
  options_.key = from_environment(options_.key, "PILEFLOW_KEY");
  options_.server_key = from_environment(options_.server_key, "PILEFLOW_SERVER_KEY");
  if (options_.attempts < 1) throw std::invalid_argument("--retries: at least one try is needed");
  if (options_.reply_timeout <= std::chrono::duration<double>::zero()) {
    throw std::invalid_argument("--timeout must be positive");
  }
  if (!options_.key.empty()) {
    if (options_.server_key.empty()) {
      throw std::invalid_argument("--key needs the server's public key too: --server-key FILE or PILEFLOW_SERVER_KEY");
    }
    keys_ = protocol::read_key_pair(options_.key);
    server_public_key_ = protocol::read_public_key(options_.server_key);
  } else if (!options_.server_key.empty()) {
    throw std::invalid_argument("--server-key needs your own key pair too: --key PREFIX or PILEFLOW_KEY");
  }
}

Connection::~Connection() { close(); }

void Connection::open() {
  close();
  socket_.emplace(context_, zmq::socket_type::req);
  socket_->set(zmq::sockopt::linger, 0);
  int events = ZMQ_EVENT_CONNECTED | ZMQ_EVENT_CONNECT_RETRIED;
  if (keys_) {
    socket_->set(zmq::sockopt::curve_serverkey, server_public_key_);
    socket_->set(zmq::sockopt::curve_publickey, keys_->public_key);
    socket_->set(zmq::sockopt::curve_secretkey, keys_->secret_key);
    events |= ZMQ_EVENT_HANDSHAKE_FAILED_AUTH | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL;
  }
  // The monitor tells a refused connection (nothing listens: fail fast) from a slow daemon.
  const std::string address = "inproc://pileflow-monitor-" + std::to_string(++opened_);
  if (zmq_socket_monitor(socket_->handle(), address.c_str(), events) != 0) throw zmq::error_t();
  monitor_.emplace(context_, zmq::socket_type::pair);
  monitor_->set(zmq::sockopt::linger, 0);
  monitor_->connect(address);
  socket_->connect(options_.endpoint);
}

void Connection::close() {
  if (socket_ && monitor_) zmq_socket_monitor(socket_->handle(), nullptr, 0);
  monitor_.reset();
  socket_.reset();
}

Connection::SocketEvent Connection::socket_event() {
  SocketEvent seen = SocketEvent::none;
  if (!monitor_) return seen;
  zmq::message_t event;
  while (monitor_->recv(event, zmq::recv_flags::dontwait)) {
    std::uint16_t kind = 0;
    if (event.size() >= sizeof kind) std::memcpy(&kind, event.data(), sizeof kind);
    zmq::message_t address;
    if (event.more()) (void)monitor_->recv(address, zmq::recv_flags::dontwait);
    if (kind == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH || kind == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL) {
      return SocketEvent::authentication_refused;
    }
    if (kind == ZMQ_EVENT_CONNECTED) {
      connected_once_ = true;
      seen = SocketEvent::connected;
    }
    if (kind == ZMQ_EVENT_CONNECT_RETRIED && seen != SocketEvent::connected) seen = SocketEvent::refused;
  }
  return seen;
}

proto::Reply Connection::call(proto::Request request) {
  request.set_protocol_version(protocol::kVersion);
  if (request.claimed_user().empty()) request.set_claimed_user(local_user_name());
  std::string bytes;
  request.SerializeToString(&bytes);
  const auto timeout = std::chrono::duration_cast<std::chrono::milliseconds>(options_.reply_timeout);
  int refusals = 0;
  for (int attempt = 1; attempt <= options_.attempts; ++attempt) {
    if (!socket_) open();
    send_uninterrupted(*socket_, bytes);
    std::vector<zmq::pollitem_t> items = {{socket_->handle(), 0, ZMQ_POLLIN, 0}};
    if (monitor_) items.push_back({monitor_->handle(), 0, ZMQ_POLLIN, 0});
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    bool refused = false;
    while (std::chrono::steady_clock::now() < deadline && !refused) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      try {
        zmq::poll(items, std::max(left, std::chrono::milliseconds(1)));
      } catch (const zmq::error_t& e) {
        // A signal (SIGTERM to a pull worker waiting for its next job, say) is not a lost
        // daemon: wait on for the reply; the caller sees the flag its handler set.
        if (e.num() == EINTR) continue;
        throw;
      }
      if (items[0].revents & ZMQ_POLLIN) {
        zmq::message_t message;
        (void)socket_->recv(message, zmq::recv_flags::none);
        proto::Reply reply;
        if (!reply.ParseFromArray(message.data(), static_cast<int>(message.size()))) {
          throw DaemonUnavailable("the reply from " + options_.endpoint + " is not a pileflow Reply; is that pileflowd?");
        }
        if (reply.code() != proto::OK) throw RequestRefused(reply.code(), reply.message());
        return reply;
      }
      if (monitor_ && (items[1].revents & ZMQ_POLLIN)) {
        const SocketEvent event = socket_event();
        if (event == SocketEvent::authentication_refused) {
          close();
          throw DaemonUnavailable("pileflowd at " + options_.endpoint +
                                  " refused our CURVE key: ask its admin to add your public key (" + options_.key +
                                  ".public) to the users file, and check --server-key");
        }
        // Nothing listens there. Before this client ever reached a daemon that means none
        // runs: stop after a short pause per try. After it, the daemon may be restarting,
        // so the try waits its whole timeout for it to come back.
        refused = event == SocketEvent::refused && !connected_once_;
      }
    }
    close();  // a REQ socket that missed its reply cannot send again: reopen it
    if (refused) {
      ++refusals;
      if (attempt < options_.attempts) std::this_thread::sleep_for(kRefusedPause);
    }
  }
  if (refusals == options_.attempts) {
    throw DaemonUnavailable("nothing listens at " + options_.endpoint + " (connection refused, " +
                            std::to_string(options_.attempts) +
                            " tries): is it running? Start it with `pileflowd`, or point --endpoint / "
                            "PILEFLOW_ENDPOINT at it");
  }
  std::string hint = keys_ ? "; if it requires CURVE keys, check --key and --server-key"
                           : "; if it requires CURVE keys, pass --key and --server-key";
  throw DaemonUnavailable("no reply from pileflowd at " + options_.endpoint + " after " +
                          std::to_string(options_.attempts) + " tries of " + seconds_text(options_.reply_timeout) +
                          " each: is it running? Start it with `pileflowd`, or point --endpoint / PILEFLOW_ENDPOINT at "
                          "it" + hint);
}

}  // namespace pileflow::client
