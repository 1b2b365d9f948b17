#pragma once
// The ZAP handler (ZeroMQ RFC 27): libzmq asks it about every CURVE handshake; a key on
// the users list is accepted with the user's name as User-Id, any other key is refused.
#include <zmq.hpp>

#include "proto/keys.h"

namespace pileflow::server {

// Reads one ZAP request from the socket and answers it.
void answer_zap(zmq::socket_t& zap, const protocol::Users& users);

}  // namespace pileflow::server
