// Whatever arrives, the daemon answers with an error and keeps serving, and the store
// stays intact: every refused spec value, random and truncated bytes, unknown versions.
#include <random>

#include <google/protobuf/descriptor.h>
#include <gtest/gtest.h>

#include "core/job/spec.h"
#include "pileflow.pb.h"
#include "proto/protocol.h"
#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

proto::Reply send(const Daemon& daemon, const std::string& bytes) {
  const auto reply = raw_request(daemon.endpoint(), bytes);
  EXPECT_TRUE(reply.has_value()) << "no reply";
  proto::Reply parsed;
  if (reply) {
    EXPECT_TRUE(parsed.ParseFromString(*reply));
  }
  EXPECT_EQ(parsed.protocol_version(), protocol::kVersion);
  return parsed;
}

proto::Request submit_request(const proto::JobSpec& spec) {
  proto::Request request;
  request.set_protocol_version(protocol::kVersion);
  request.set_claimed_user("tester");
  *request.mutable_submit()->add_specs() = spec;
  return request;
}

void set_number(proto::JobSpec& spec, const std::string& field, double value) {
  const auto* descriptor = spec.GetDescriptor()->FindFieldByName(field);
  const auto* reflection = spec.GetReflection();
  if (descriptor->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
    reflection->SetDouble(&spec, descriptor, value);
  } else {
    ASSERT_EQ(descriptor->cpp_type(), google::protobuf::FieldDescriptor::CPPTYPE_UINT32) << field;
    reflection->SetUInt32(&spec, descriptor, static_cast<std::uint32_t>(value));
  }
}

TEST(Service, EveryRefusedSpecValueIsAnsweredWithItsField) {
  TempDir dir;
  Daemon daemon(dir);
  // Each field with a value outside its allowed range (core/job/spec.cpp validate()).
  const std::vector<std::pair<std::string, double>> refused = {
      {"dimension", 4},           {"grain_diameter_mm", 0},   {"grain_mass_g", -1},     {"gravity_mm_s2", 0},
      {"min_diameter_ratio", 0.3}, {"stiffness_kn", 10},      {"kt_over_kn", 1.5},      {"friction_mu", -0.1},
      {"restitution", 0},         {"restitution", 1.5},       {"dt_fraction", 5},       {"amplitude_mm", -0.01},
      {"frequency_hz", -1},       {"ramp_s", -1},             {"disk_radius_mm", 1},    {"fill_fraction", 0.9},
      {"initial_slope", 0.01},    {"settle_energy", 0},       {"settle_hold_s", -1},    {"settle_max_s", 0},
      {"duration_s", -1},         {"sample_rate_hz", 0},      {"flux_window_s", 0},     {"column_width_mm", 0},
      {"velocity_periods", 0},    {"slope_half_window_mm", 0}, {"checkpoint_every_s", 0},
      {"grain_diameter_mm", std::nan("")}, {"duration_s", std::numeric_limits<double>::infinity()}};
  for (const auto& [field, value] : refused) {
    auto spec = job::preset("small-2d");
    set_number(spec, field, value);
    const auto reply = send(daemon, submit_request(spec).SerializeAsString());
    EXPECT_EQ(reply.code(), proto::INVALID_SPEC) << field << " = " << value;
    EXPECT_NE(reply.message().find(field), std::string::npos) << reply.message();
    EXPECT_NE(reply.message().find("allowed"), std::string::npos) << reply.message();
  }
  auto ndt = job::preset("small-2d");
  ndt.set_model(proto::MODEL_NDT);
  ndt.set_ndt_c(0.1);
  ndt.set_ndt_mu(0.5);
  ndt.set_ndt_initial("somewhere");
  EXPECT_EQ(send(daemon, submit_request(ndt).SerializeAsString()).code(), proto::INVALID_SPEC);
  auto sweep = submit_request(job::preset("small-2d"));
  auto bad = job::preset("small-2d");
  bad.set_restitution(3);
  *sweep.mutable_submit()->add_specs() = bad;
  const auto sweep_reply = send(daemon, sweep.SerializeAsString());
  EXPECT_EQ(sweep_reply.code(), proto::INVALID_SPEC);
  EXPECT_NE(sweep_reply.message().find("spec 2 of 2"), std::string::npos) << sweep_reply.message();
  // Nothing of a refused submit was stored.
  EXPECT_EQ(daemon.client_json({"ls"}).size(), 0u);

  // The client says the same before sending.
  const auto client = daemon.client({"submit", "--preset", "small-2d", "--set", "restitution=1.5"});
  EXPECT_EQ(client.exit_code, 2);  // bad input (README.md, "Exit statuses")
  EXPECT_NE(client.err.find("restitution"), std::string::npos);
  const auto unknown = daemon.client({"submit", "--preset", "small-2d", "--set", "no_such_field=1"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_EQ(daemon.client({"submit", "--preset", "no-such-preset"}).exit_code, 2);
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
}

TEST(Service, GarbageBytesAndUnknownVersionsGetErrorReplies) {
  TempDir dir;
  Daemon daemon(dir);
  proto::Request list;
  list.set_protocol_version(protocol::kVersion);
  list.mutable_list()->set_limit(10);
  const std::string valid = list.SerializeAsString();

  proto::Request future = list;
  future.set_protocol_version(protocol::kVersion + 1);
  const auto version_reply = send(daemon, future.SerializeAsString());
  EXPECT_EQ(version_reply.code(), proto::BAD_VERSION);
  EXPECT_NE(version_reply.message().find("protocol version"), std::string::npos);
  proto::Request unversioned = list;
  unversioned.clear_protocol_version();
  EXPECT_EQ(send(daemon, unversioned.SerializeAsString()).code(), proto::BAD_VERSION);

  proto::Request empty;
  empty.set_protocol_version(protocol::kVersion);
  EXPECT_EQ(send(daemon, empty.SerializeAsString()).code(), proto::BAD_REQUEST);
  EXPECT_EQ(send(daemon, "").code(), proto::BAD_VERSION);  // zero bytes parse as an empty, versionless Request

  // A submit that is cut at every length.
  const std::string submit = submit_request(job::preset("small-2d")).SerializeAsString();
  for (std::size_t size = 1; size < submit.size(); ++size) {
    const auto reply = send(daemon, submit.substr(0, size));
    EXPECT_NE(reply.code(), proto::OK) << "accepted a submit cut to " << size << " bytes";
    EXPECT_NE(reply.code(), proto::INTERNAL) << reply.message();
  }
  std::mt19937 random(20240601);
  for (int i = 0; i < 300; ++i) {
    std::string bytes(static_cast<std::size_t>(random() % 200), '\0');
    for (auto& b : bytes) b = static_cast<char>(random());
    const auto reply = send(daemon, bytes);
    EXPECT_NE(reply.code(), proto::INTERNAL) << reply.message();
  }
  // Bad fields inside well-formed requests.
  proto::Request show;
  show.set_protocol_version(protocol::kVersion);
  show.mutable_show()->set_id(-5);
  EXPECT_EQ(send(daemon, show.SerializeAsString()).code(), proto::BAD_REQUEST);
  show.mutable_show()->set_id(12345);
  EXPECT_EQ(send(daemon, show.SerializeAsString()).code(), proto::NOT_FOUND);
  proto::Request bad_state = list;
  bad_state.mutable_list()->set_state("sleeping");
  EXPECT_EQ(send(daemon, bad_state.SerializeAsString()).code(), proto::BAD_REQUEST);
  proto::Request table;
  table.set_protocol_version(protocol::kVersion);
  table.mutable_table()->add_by("colour");
  EXPECT_EQ(send(daemon, table.SerializeAsString()).code(), proto::BAD_REQUEST);
  proto::Request user = list;
  user.set_claimed_user(std::string(500, 'x'));
  EXPECT_EQ(send(daemon, user.SerializeAsString()).code(), proto::BAD_REQUEST);

  EXPECT_TRUE(daemon.alive());
  EXPECT_EQ(send(daemon, valid).code(), proto::OK);
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
}

}  // namespace
}  // namespace pileflow::testing
