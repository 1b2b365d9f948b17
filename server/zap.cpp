#include "server/zap.h"

#include <iostream>
#include <vector>

#include <zmq_addon.hpp>

#include "proto/protocol.h"

namespace pileflow::server {

void answer_zap(zmq::socket_t& zap, const protocol::Users& users) {
  std::vector<zmq::message_t> request;
  if (!zmq::recv_multipart(zap, std::back_inserter(request), zmq::recv_flags::dontwait)) return;
  // version, request id, domain, address, identity, mechanism, credentials...
  std::string status = "400", text = "malformed ZAP request", user_id;
  const std::string request_id = request.size() > 1 ? request[1].to_string() : std::string();
  if (request.size() >= 7 && request[0].to_string_view() == protocol::kZapVersion) {
    const auto mechanism = request[5].to_string_view();
    if (mechanism != "CURVE") {
      text = "only CURVE is accepted";
    } else if (const protocol::User* user = users.find_by_raw_key(request[6].to_string_view())) {
      status = "200";
      text = "OK";
      user_id = user->name;
    } else {
      text = "key not on the users list";
      std::cerr << "pileflowd: refused a CURVE client from " << request[3].to_string() << ": key not listed\n";
    }
  }
  std::vector<zmq::message_t> reply;
  reply.emplace_back(protocol::kZapVersion.data(), protocol::kZapVersion.size());
  reply.emplace_back(request_id.data(), request_id.size());
  reply.emplace_back(status.data(), status.size());
  reply.emplace_back(text.data(), text.size());
  reply.emplace_back(user_id.data(), user_id.size());
  reply.emplace_back();  // metadata
  zmq::send_multipart(zap, reply);
}

}  // namespace pileflow::server
