// JobSpec presets, the --set parser and the one validation function.
#include <gtest/gtest.h>

#include "core/job/spec.h"

namespace pileflow::job {
namespace {

std::string refusal(const proto::JobSpec& spec) {
  try {
    validate(spec);
  } catch (const SpecError& e) {
    return e.what();
  }
  return "";
}

TEST(Spec, PresetsAreCompleteAndValid) {
  for (const auto& name : preset_names()) {
    SCOPED_TRACE(name);
    EXPECT_NO_THROW(validate(preset(name)));
  }
  EXPECT_THROW(preset("paper-4d"), SpecError);
}

TEST(Spec, SetParsesByFieldNameInLabUnits) {
  proto::JobSpec s = preset("small-2d");
  apply_assignment(s, "amplitude_mm=0.06");
  apply_assignment(s, "seed=42");
  apply_assignment(s, "model=ndt");
  apply_assignment(s, "analysis_r_mm=2,4,6");
  EXPECT_DOUBLE_EQ(s.amplitude_mm(), 0.06);
  EXPECT_EQ(s.seed(), 42U);
  EXPECT_EQ(s.model(), proto::MODEL_NDT);
  ASSERT_EQ(s.analysis_r_mm_size(), 3);
  EXPECT_DOUBLE_EQ(s.analysis_r_mm(2), 6.0);
}

TEST(Spec, BadKeysAndValuesNameTheField) {
  proto::JobSpec s = preset("small-2d");
  try {
    apply_assignment(s, "amplitude=1");
    FAIL();
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("amplitude_mm"), std::string::npos) << "lists the allowed keys";
  }
  EXPECT_THROW(apply_assignment(s, "seed=-3"), SpecError);
  EXPECT_THROW(apply_assignment(s, "restitution=high"), SpecError);
  EXPECT_THROW(apply_assignment(s, "restitution"), SpecError);
}

TEST(Spec, EveryRangeIsEnforcedWithFieldValueAndRange) {
  struct Bad { const char* key; const char* value; };
  const Bad cases[] = {
      {"dimension", "4"},        {"restitution", "0"},     {"restitution", "1.5"},
      {"dt_fraction", "5"},      {"stiffness_kn", "1"},    {"friction_mu", "-0.1"},
      {"kt_over_kn", "2"},       {"disk_radius_mm", "1"},  {"fill_fraction", "0.95"},
      {"duration_s", "-1"},      {"sample_rate_hz", "0"},  {"flux_window_s", "0"},
      {"analysis_r_mm", "50"},   {"amplitude_mm", "100"},  {"grain_diameter_mm", "0"},
  };
  for (const Bad& c : cases) {
    proto::JobSpec s = preset("small-2d");
    apply_assignment(s, std::string(c.key) + "=" + c.value);
    const std::string message = refusal(s);
    SCOPED_TRACE(c.key);
    EXPECT_NE(message.find(c.key), std::string::npos) << message;
    EXPECT_NE(message.find("allowed"), std::string::npos) << message;
  }
  // SPEC §3: a step coarser than t_col/10 is refused, t_col/10 itself is allowed.
  proto::JobSpec s = preset("small-2d");
  s.set_dt_fraction(10.0);
  EXPECT_EQ(refusal(s), "");
}

// A vibrated floor at f = 0 makes v_vib = A 2 pi f zero (SPEC §5), and the fits divide by it:
// refused, naming the field, the value and what is allowed. No vibration at all (A = 0) stays
// accepted at any frequency.
TEST(Spec, ZeroFrequencyWithAmplitudeIsRefused) {
  proto::JobSpec s = preset("small-2d");
  apply_assignment(s, "frequency_hz=0");
  const std::string message = refusal(s);
  EXPECT_NE(message.find("frequency_hz = 0"), std::string::npos) << message;
  EXPECT_NE(message.find("allowed (0, 1e+05] when amplitude_mm > 0"), std::string::npos) << message;
  apply_assignment(s, "amplitude_mm=0");
  EXPECT_EQ(refusal(s), "");
  apply_assignment(s, "frequency_hz=0.5");
  apply_assignment(s, "amplitude_mm=0.04");
  EXPECT_EQ(refusal(s), "");
}

TEST(Spec, HashIgnoresExecutionFieldsOnly) {
  proto::JobSpec a = preset("small-2d");
  proto::JobSpec b = a;
  b.set_checkpoint_every_s(5.0);
  b.set_preset("renamed");
  EXPECT_EQ(spec_hash(a), spec_hash(b));
  b.set_seed(a.seed() + 1);
  EXPECT_NE(spec_hash(a), spec_hash(b));
}

// The contact law is a spec field; each law reads only its own parameters, and only those
// enter the hash (so a linear spec hashes as it did before the field existed).
TEST(Spec, ContactLawChoosesItsParametersAndItsHash) {
  proto::JobSpec linear = preset("small-2d");
  EXPECT_EQ(linear.contact_law(), proto::CONTACT_LAW_LINEAR);
  proto::JobSpec other_modulus = linear;
  other_modulus.set_youngs_modulus(5e6);
  EXPECT_EQ(spec_hash(linear), spec_hash(other_modulus)) << "the linear law does not read E";
  proto::JobSpec without = linear;
  without.clear_youngs_modulus();
  without.clear_poisson_ratio();
  EXPECT_EQ(spec_hash(linear), spec_hash(without));

  proto::JobSpec hertz = linear;
  apply_assignment(hertz, "contact_law=hertz_mindlin");
  EXPECT_EQ(hertz.contact_law(), proto::CONTACT_LAW_HERTZ_MINDLIN);
  EXPECT_EQ(refusal(hertz), "");
  EXPECT_NE(spec_hash(hertz), spec_hash(linear));
  proto::JobSpec hertz_kn = hertz;
  hertz_kn.set_stiffness_kn(3e4);
  EXPECT_EQ(spec_hash(hertz), spec_hash(hertz_kn)) << "Hertz-Mindlin does not read k_n";
  proto::JobSpec hertz_e = hertz;
  hertz_e.set_youngs_modulus(5e6);
  EXPECT_NE(spec_hash(hertz), spec_hash(hertz_e));

  // One validator with the law's ranges: E and nu are checked for Hertz-Mindlin only.
  hertz.set_poisson_ratio(0.6);
  EXPECT_NE(refusal(hertz).find("invalid poisson_ratio = 0.6: allowed [0, 0.5]"), std::string::npos)
      << refusal(hertz);
  linear.set_poisson_ratio(0.6);
  EXPECT_EQ(refusal(linear), "");
  hertz.set_poisson_ratio(0.25);
  hertz.set_restitution(0.02);
  EXPECT_NE(refusal(hertz).find("restitution = 0.02: allowed [0.05, 1] with the hertz_mindlin law"),
            std::string::npos)
      << refusal(hertz);
  try {
    apply_assignment(hertz, "contact_law=hertz");
    FAIL();
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("allowed linear or hertz_mindlin"), std::string::npos) << e.what();
  }
}

// sector_deg (tests/job/test_sector_job.cpp runs one): a divisor of 360 from 30 to 180, for
// a 3D DEM job on a disk at least four posts wide.
TEST(Spec, SectorRefusedWhereItCannotHold) {
  const auto sector_spec = [](double degrees) {
    proto::JobSpec s = preset("small-3d");
    s.set_disk_radius_mm(8.0);
    s.set_sector_deg(degrees);
    return s;
  };
  EXPECT_EQ(refusal(sector_spec(90)), "");
  for (double bad : {50.0, 360.0, 20.0, -60.0, 240.0}) {
    const std::string message = refusal(sector_spec(bad));
    EXPECT_NE(message.find("sector_deg"), std::string::npos) << bad << ": " << message;
    EXPECT_NE(message.find("30, 36, 40, 45, 60, 72, 90, 120, 180"), std::string::npos) << message;
  }
  proto::JobSpec planar = preset("small-2d");
  planar.set_sector_deg(90);
  EXPECT_NE(refusal(planar).find("sector_deg"), std::string::npos);
  proto::JobSpec continuum = sector_spec(90);
  continuum.set_model(proto::MODEL_NDT);
  EXPECT_NE(refusal(continuum).find("sector_deg"), std::string::npos);
  // The post takes a few grain diameters: a disk not four times wider is refused.
  proto::JobSpec small = sector_spec(30);
  small.set_disk_radius_mm(5.0);
  const std::string message = refusal(small);
  EXPECT_NE(message.find("disk_radius_mm"), std::string::npos) << message;
  EXPECT_NE(message.find("post on the axis"), std::string::npos) << message;
}

}  // namespace
}  // namespace pileflow::job
