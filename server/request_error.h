#pragma once
// A request the daemon refuses: the code and a message the person can act on travel back
// in the Reply.
#include <stdexcept>
#include <string>

#include "pileflow.pb.h"

namespace pileflow::server {

class RequestError : public std::runtime_error {
 public:
  RequestError(proto::ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  proto::ErrorCode code() const { return code_; }

 private:
  proto::ErrorCode code_;
};

}  // namespace pileflow::server
