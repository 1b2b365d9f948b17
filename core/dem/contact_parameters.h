#pragma once
// The parameters a user chooses for a contact law, with their defaults and allowed ranges
// (the one validator, validate_contact in contact_law.h, reads these).
#include <string>

#include "pileflow.pb.h"

namespace pileflow::dem {

// What a user chooses, whatever the law. The one place for the defaults of a scene file and
// of a job (the linear law of SPEC §3; E and nu for Hertz-Mindlin, docs/physics.md).
struct ContactParameters {
  proto::ContactLaw law = proto::CONTACT_LAW_LINEAR;
  double normal_stiffness = 1e4;           // k_n, m g / d (linear)
  double stiffness_ratio = 2.0 / 7.0;      // k_t / k_n (linear)
  double youngs_modulus = 1e6;             // E, m g / d^2 (hertz_mindlin)
  double poisson_ratio = 0.25;             // nu (hertz_mindlin)
  double friction = 0.8;                   // mu_m
  double restitution = 0.8;                // e, normal restitution of two largest grains
};

// One parameter of a law: its key in scene files, its JobSpec field, the member it sets
// and the values allowed (the one validator, validate_contact, reads these).
struct ContactParameter {
  const char* scene_key;
  const char* spec_field;
  double ContactParameters::*member;
  double lo, hi;
  bool lo_open, hi_open;
  const char* meaning;
};

namespace contact_parameter {
inline constexpr ContactParameter normal_stiffness{"k_n", "stiffness_kn", &ContactParameters::normal_stiffness,
                                                   1e2, 1e8, false, false, "normal stiffness k_n, m g / d"};
inline constexpr ContactParameter stiffness_ratio{"kt_over_kn", "kt_over_kn", &ContactParameters::stiffness_ratio,
                                                  0.0, 1.0, false, false, "tangential over normal stiffness"};
inline constexpr ContactParameter youngs_modulus{"youngs_modulus", "youngs_modulus",
                                                 &ContactParameters::youngs_modulus, 1e2, 1e12, false, false,
                                                 "Young's modulus E, m g / d^2"};
inline constexpr ContactParameter poisson_ratio{"poisson_ratio", "poisson_ratio", &ContactParameters::poisson_ratio,
                                                0.0, 0.5, false, false, "Poisson ratio nu"};
inline constexpr ContactParameter friction{"mu_m", "friction_mu", &ContactParameters::friction, 0.0, 10.0, false,
                                           false, "microscopic friction mu_m"};
inline constexpr ContactParameter restitution{"restitution", "restitution", &ContactParameters::restitution, 0.0, 1.0,
                                              true, false, "normal restitution e"};
}  // namespace contact_parameter

// A parameter out of range, or a law that does not exist: the field (in the caller's
// naming), the value and what is allowed.
struct ContactError {
  std::string field, value, allowed;
};

}  // namespace pileflow::dem
