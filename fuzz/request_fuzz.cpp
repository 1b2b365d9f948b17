// A request through the daemon's decode-and-handle path (server::answer) on a temporary
// store: any bytes get a Reply, never a crash; the store stays intact.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <memory>

#include "fuzz/fuzz.h"
#include "server/handlers.h"

namespace {

struct Service {
  std::filesystem::path dir;
  std::unique_ptr<pileflow::server::Store> store;
  std::unique_ptr<pileflow::server::WorkerPool> pool;
  Service() {
    dir = std::filesystem::temp_directory_path() / ("pileflow_fuzz_request_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    store = std::make_unique<pileflow::server::Store>(dir / "store.sqlite");
    pool = std::make_unique<pileflow::server::WorkerPool>(1);
  }
  ~Service() {
    pool.reset();
    store.reset();
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Service service;
  pileflow::server::HandlerContext context{*service.store, *service.pool, false};
  const auto reply =
      pileflow::server::answer(context, std::string(reinterpret_cast<const char*>(data), size), {"fuzz", false});
  if (reply.code() == pileflow::proto::INTERNAL) std::abort();  // a request must never break the daemon
  return 0;
}
