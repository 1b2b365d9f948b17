#pragma once
// The client's side of the protocol: one request, one reply, Lazy-Pirate style. Each try
// waits a bounded time; after a timeout the socket is closed and reopened and the request
// sent again, a bounded number of times, then a DaemonUnavailable says what to do. A
// refused connection (nothing listens on the port) ends a try at once.
#include <chrono>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <zmq.hpp>

#include "pileflow.pb.h"
#include "proto/keys.h"
#include "proto/protocol.h"

namespace pileflow::client {

struct ConnectionOptions {
  std::string endpoint;    // --endpoint, else PILEFLOW_ENDPOINT, else the default
  std::string key;         // --key PREFIX, else PILEFLOW_KEY; empty: no CURVE
  std::string server_key;  // --server-key FILE, else PILEFLOW_SERVER_KEY
  std::chrono::duration<double> reply_timeout = protocol::kReplyTimeout;
  int attempts = protocol::kAttempts;
};

// The daemon did not answer (not running, restarting, or refusing our key).
class DaemonUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The daemon answered with an error code.
class RequestRefused : public std::runtime_error {
 public:
  RequestRefused(proto::ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  proto::ErrorCode code() const { return code_; }

 private:
  proto::ErrorCode code_;
};

class Connection {
 public:
  // Resolves the environment defaults and reads the key files.
  explicit Connection(ConnectionOptions options);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Fills in the protocol version and user; throws DaemonUnavailable or RequestRefused.
  proto::Reply call(proto::Request request);

  const std::string& endpoint() const { return options_.endpoint; }

 private:
  void open();
  void close();
  enum class SocketEvent { none, connected, refused, authentication_refused };
  // Drains the socket monitor: the CURVE handshake refused by the server's ZAP handler, a
  // connection made, or a connection refused (retried without having connected).
  SocketEvent socket_event();
  // Between tries after a refused connection.
  static constexpr std::chrono::milliseconds kRefusedPause{150};

  ConnectionOptions options_;
  std::optional<protocol::KeyPair> keys_;
  std::string server_public_key_;
  zmq::context_t context_;
  std::optional<zmq::socket_t> socket_;
  std::optional<zmq::socket_t> monitor_;
  int opened_ = 0;
  bool connected_once_ = false;  // this client has reached a daemon at least once
};

// Who this client says it is when the daemon does not authenticate: PILEFLOW_USER, USER,
// or the login name.
std::string local_user_name();

}  // namespace pileflow::client
