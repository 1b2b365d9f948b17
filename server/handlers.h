#pragma once
// One function per request kind. Every request is validated here, whatever the client
// sent; a refusal is a RequestError that becomes an error Reply.
#include <string>

#include "pileflow.pb.h"
#include "server/job_files.h"
#include "server/store.h"
#include "server/worker_endpoint.h"
#include "server/worker_pool.h"

namespace pileflow::server {

struct Caller {
  std::string name;
  bool admin = false;
  bool worker = false;  // a key listed with the worker role
};

struct HandlerContext {
  Store& store;
  WorkerPool& pool;
  bool authenticated;  // CURVE with --users: names come from keys, not from requests
  const JobFiles* files = nullptr;  // snapshots and settled piles beside the store
  RemoteJobs* remote = nullptr;  // remote workers (pileflow worker, Slurm)
};

// Parses the bytes as a Request and answers it. Never throws.
proto::Reply answer(HandlerContext& context, const std::string& request_bytes, const Caller& authenticated_caller);

}  // namespace pileflow::server
