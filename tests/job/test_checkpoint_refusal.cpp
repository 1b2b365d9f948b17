// A job checkpoint that cannot continue the run exactly is refused, never resumed from: any
// single byte changed, any cut, another spec, another build. The job then starts over (with a
// warning event) and ends with the uninterrupted state_hash.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>

#include "core/job/dem_job.h"
#include "core/job/run.h"
#include "core/job/spec.h"
#include "core/util/build_info.h"
#include "fuzz/checkpoint_seal.h"

namespace pileflow::job {
namespace {

// A small pile (disk radius 3 mm = 6 d) so that every byte of its checkpoint can be tried;
// long enough (0.25 s) that the checkpoint taken half way holds profiles and a velocity window.
proto::JobSpec tiny_spec() {
  proto::JobSpec s = preset("small-2d");
  s.set_disk_radius_mm(3.0);
  s.set_slope_half_window_mm(1.0);
  s.set_column_width_mm(0.5);
  s.set_duration_s(0.25);
  s.set_settle_max_s(0.3);
  return s;
}

struct Reference {
  std::string state_hash;
  std::vector<std::string> checkpoints;
};

const Reference& reference() {
  static const Reference r = [] {
    Reference out;
    Hooks hooks;
    hooks.checkpoint = [&](std::string&& bytes) { out.checkpoints.push_back(std::move(bytes)); };
    hooks.checkpoint_every = std::chrono::duration<double>(1e-9);  // at every poll
    out.state_hash = run(tiny_spec(), hooks, {}).result.state_hash();
    return out;
  }();
  return r;
}

const std::string& middle_checkpoint() { return reference().checkpoints.at(reference().checkpoints.size() / 2); }

bool refused(const std::string& bytes, bool verify_checksum = true) {
  try {
    check_checkpoint(bytes, tiny_spec(), verify_checksum);
  } catch (const CheckpointRefused&) {
    return true;
  }
  return false;
}

// Runs from a checkpoint; returns the state_hash and the warning events.
std::pair<std::string, std::vector<std::string>> resume_from(const std::string& bytes,
                                                             const proto::JobSpec& spec = tiny_spec()) {
  std::vector<std::string> warnings;
  Hooks hooks;
  hooks.event = [&](const EventNote& note) {
    if (note.kind == "warning") warnings.push_back(note.message);
  };
  RunOptions options;
  options.resume = &bytes;
  return {run(spec, hooks, options).result.state_hash(), warnings};
}

TEST(CheckpointRefusal, IntactCheckpointIsAcceptedAndResumes) {
  ASSERT_GT(reference().checkpoints.size(), 10U);
  EXPECT_FALSE(refused(middle_checkpoint()));
  const auto [hash, warnings] = resume_from(middle_checkpoint());
  EXPECT_EQ(hash, reference().state_hash);
  EXPECT_TRUE(warnings.empty());
}

TEST(CheckpointRefusal, EverySingleByteChangedIsRefused) {
  const std::string& good = middle_checkpoint();
  std::size_t tried = 0;
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (const unsigned char flip : {0x01, 0x80, 0xff}) {
      std::string bad = good;
      bad[i] = static_cast<char>(static_cast<unsigned char>(bad[i]) ^ flip);
      ASSERT_TRUE(refused(bad)) << "byte " << i << " of " << good.size() << " xor " << int(flip);
      ++tried;
    }
  }
  EXPECT_EQ(tried, 3 * good.size());
  std::printf("checkpoint of %zu bytes: all %zu single-byte changes refused\n", good.size(), tried);
}

TEST(CheckpointRefusal, EveryCutIsRefused) {
  const std::string& good = middle_checkpoint();
  for (std::size_t size = 0; size < good.size(); ++size) {
    ASSERT_TRUE(refused(good.substr(0, size))) << "cut to " << size << " of " << good.size();
  }
  EXPECT_TRUE(refused(good + "x"));
}

// Behind the checksum the content checks stand alone: every byte changed must be either
// refused or decode to something consistent, never crash, hang or allocate from a corrupt
// count (the sanitizer build runs this too).
TEST(CheckpointRefusal, ContentChecksHoldWithoutTheChecksum) {
  const std::string& good = middle_checkpoint();
  std::size_t refusals = 0;
  for (std::size_t i = 0; i < good.size(); ++i) {
    std::string bad = good;
    bad[i] = static_cast<char>(static_cast<unsigned char>(bad[i]) ^ 0xff);
    refusals += refused(bad, false);
  }
  // Among them, the magic and the build id, so at least those bytes are refused.
  EXPECT_GE(refusals, 4 + 8 + util::build_id().size());
  std::printf("without the checksum: %zu of %zu single-byte changes refused by the content checks, none crashed\n",
              refusals, good.size());
}

TEST(CheckpointRefusal, CorruptCheckpointStartsOverWithAWarningAndTheUninterruptedHash) {
  std::string bad = middle_checkpoint();
  bad[bad.size() / 2] = static_cast<char>(bad[bad.size() / 2] ^ 0x10);
  const auto [hash, warnings] = resume_from(bad);
  EXPECT_EQ(hash, reference().state_hash);
  ASSERT_EQ(warnings.size(), 1U);
  EXPECT_NE(warnings[0].find("checkpoint refused: corrupt or cut"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("starting over"), std::string::npos) << warnings[0];
}

// A checkpoint whose build id is another's (checksum made valid again, as another build would
// have written it) is refused by name.
TEST(CheckpointRefusal, CheckpointOfAnotherBuildIsRefused) {
  std::string other = middle_checkpoint();
  const std::string& id = util::build_id();
  const auto at = other.find(id);
  ASSERT_NE(at, std::string::npos);
  other[at + id.size() - 1] = other[at + id.size() - 1] == 'x' ? 'y' : 'x';
  const std::uint64_t checksum = fnv1a64(other.data(), other.size() - 8);
  std::memcpy(other.data() + other.size() - 8, &checksum, 8);
  const auto [hash, warnings] = resume_from(other);
  EXPECT_EQ(hash, reference().state_hash);
  ASSERT_EQ(warnings.size(), 1U);
  EXPECT_NE(warnings[0].find("written by another build"), std::string::npos) << warnings[0];
}

TEST(CheckpointRefusal, CheckpointOfAnotherSpecStartsOver) {
  proto::JobSpec other = tiny_spec();
  other.set_seed(other.seed() + 1);
  const std::string fresh = run(other, {}, {}).result.state_hash();
  const auto [hash, warnings] = resume_from(middle_checkpoint(), other);
  EXPECT_EQ(hash, fresh);
  ASSERT_EQ(warnings.size(), 1U);
  EXPECT_NE(warnings[0].find("different job spec"), std::string::npos) << warnings[0];
}

// The fuzz target seals checkpoint bodies as this build would (fuzz/checkpoint_seal.h): the
// body of a real checkpoint, sealed again, must be accepted, or the fuzzer would only ever
// reach the envelope checks.
TEST(CheckpointRefusal, FuzzSealOfARealBodyIsAccepted) {
  const std::string& good = middle_checkpoint();
  ASSERT_EQ(fuzz::tiny_spec().SerializeAsString(), tiny_spec().SerializeAsString());
  const std::size_t header = fuzz::header_size(tiny_spec());
  const std::string body = good.substr(header, good.size() - header - 8);
  EXPECT_EQ(fuzz::seal(body, tiny_spec()), good);
  EXPECT_FALSE(refused(fuzz::seal(body, tiny_spec())));
}

}  // namespace
}  // namespace pileflow::job
