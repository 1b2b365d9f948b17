#pragma once
// Protocol constants shared by pileflowd and the pileflow client: one place for the
// wire version, default endpoint and the timing of both ends.
#include <chrono>
#include <cstdint>
#include <string_view>

namespace pileflow::protocol {

using namespace std::chrono_literals;

// Bumped when a Request/Reply change would be misread by the other side.
inline constexpr std::uint32_t kVersion = 1;

inline constexpr std::string_view kDefaultEndpoint = "tcp://127.0.0.1:5555";
inline constexpr std::string_view kDefaultDatabase = "./var/pileflow.sqlite";

// Client (Lazy Pirate): wait this long for each reply, try this many times in all.
inline constexpr std::chrono::milliseconds kReplyTimeout = 2500ms;
inline constexpr int kAttempts = 3;
// How often watch/wait/events --follow ask again.
inline constexpr std::chrono::milliseconds kPollInterval = 300ms;

// Daemon: the poll loop wakes at least this often to dispatch queued jobs and see
// the shutdown flag.
inline constexpr std::chrono::milliseconds kSchedulerTick = 100ms;
// A running job writes its progress to the store at most this often.
inline constexpr std::chrono::milliseconds kProgressWriteInterval = 500ms;
// How long the answer to a submit with a request id is kept for its retries: far longer
// than any client retries (--retries x --timeout), short enough that the table stays small.
inline constexpr std::chrono::hours kRequestIdKeep{24};

// Paging and request bounds (server side; a client asking for more gets the maximum).
inline constexpr std::uint32_t kDefaultListLimit = 50;
inline constexpr std::uint32_t kMaxListLimit = 1000;
inline constexpr std::uint32_t kDefaultEventsLimit = 1000;
inline constexpr std::uint32_t kMaxEventsLimit = 10000;
inline constexpr int kMaxSpecsPerSubmit = 10000;

// ZAP (ZeroMQ RFC 27): the version string and the domain our ROUTER socket uses.
inline constexpr std::string_view kZapEndpoint = "inproc://zeromq.zap.01";
inline constexpr std::string_view kZapVersion = "1.0";
inline constexpr std::string_view kZapDomain = "pileflow";

// Job states as stored and shown.
inline constexpr std::string_view kQueued = "queued";
inline constexpr std::string_view kRunning = "running";
inline constexpr std::string_view kSucceeded = "succeeded";
inline constexpr std::string_view kFailed = "failed";
inline constexpr std::string_view kCancelled = "cancelled";

inline bool is_terminal_state(std::string_view state) {
  return state == kSucceeded || state == kFailed || state == kCancelled;
}

}  // namespace pileflow::protocol
