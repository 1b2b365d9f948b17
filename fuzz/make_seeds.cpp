// Writes the seed corpora that are not text: bodies of real checkpoints of fuzz::tiny_spec()
// (taken while settling, early in the vibration and late, after a velocity window opened),
// and one serialised Request of every kind.
// Usage: make_seeds CHECKPOINT_FOLDER REQUEST_FOLDER
#include <fstream>
#include <iostream>
#include <vector>

#include "core/job/run.h"
#include "fuzz/checkpoint_seal.h"
#include "proto/protocol.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: make_seeds CHECKPOINT_FOLDER REQUEST_FOLDER\n";
    return 2;
  }
  const auto spec = pileflow::fuzz::tiny_spec();
  std::vector<std::string> checkpoints;
  pileflow::job::Hooks hooks;
  hooks.checkpoint = [&](std::string&& bytes) { checkpoints.push_back(std::move(bytes)); };
  hooks.checkpoint_every = std::chrono::duration<double>(1e-9);
  pileflow::job::run(spec, hooks, {});
  const std::size_t header = pileflow::fuzz::header_size(spec);
  const std::size_t picks[] = {0, checkpoints.size() / 4, checkpoints.size() / 2, checkpoints.size() - 1};
  for (std::size_t k : picks) {
    const std::string& c = checkpoints.at(k);
    std::ofstream(std::string(argv[1]) + "/tiny-2d-" + std::to_string(k), std::ios::binary)
        << c.substr(header, c.size() - header - 8);
  }
  std::cout << checkpoints.size() << " checkpoints, wrote " << std::size(picks) << " seeds\n";

  using pileflow::proto::Request;
  std::vector<std::pair<std::string, Request>> requests;
  auto add = [&](const std::string& name) -> Request& {
    Request& r = requests.emplace_back(name, Request{}).second;
    r.set_protocol_version(pileflow::protocol::kVersion);
    r.set_claimed_user("alice");
    return r;
  };
  add("ping").mutable_ping();
  {
    auto* submit = add("submit").mutable_submit();
    *submit->add_specs() = spec;
    submit->set_request_id("0123456789abcdef");
  }
  {
    auto* submit = add("submit-force-sweep").mutable_submit();
    for (std::uint64_t seed : {1, 2, 3}) {
      auto s = spec;
      s.set_seed(seed);
      *submit->add_specs() = s;
    }
    submit->set_force(true);
  }
  add("list").mutable_list()->set_state("queued");
  add("show").mutable_show()->set_id(1);
  add("cancel").mutable_cancel()->set_id(1);
  add("events").mutable_events()->set_job_id(1);
  add("table").mutable_table()->add_by("restitution");
  add("export").mutable_export_()->set_id(1);
  for (const auto& [name, request] : requests) {
    std::ofstream(std::string(argv[2]) + "/" + name, std::ios::binary) << request.SerializeAsString();
  }
  std::cout << "wrote " << requests.size() << " request seeds\n";
  return 0;
}
