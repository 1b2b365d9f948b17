#pragma once
// The contact laws and their registry. A law is a type that owns, in core units (m, d, g):
//  - its constants, derived once from the parameters a user chooses (derive),
//  - the force of one pair, written over a number type T that is one double or a SIMD
//    vector of them (respond: the normal force and the tangential stiffness; the
//    tangential history, its projection and the Coulomb cap are shared by all laws,
//    core/dem/contact_batch.h),
//  - the constants a pair needs beyond the law's own (pair_constants: none for the linear
//    law, the reduced radius and damping for Hertz-Mindlin),
//  - the elastic energy stored in a contact, and the collision time that sets the step.
// The force loop is specialised on the law at compile time (World::compute_forces_in), so
// a law's arithmetic inlines into the loop.
//
// Adding a law: its own header in core/dem/laws/ (with a .cpp if it needs one), one row
// in ContactLawList below, one enum value in proto/pileflow.proto, and its test.
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>

#include "core/dem/contact_parameters.h"
#include "core/dem/laws/hertz_mindlin.h"
#include "core/dem/laws/linear.h"

namespace pileflow::dem {

// The registry: one row per law.
template <class... Laws>
struct LawList {
  using Variant = std::variant<Laws...>;
};
using ContactLawList = LawList<LinearLaw, HertzMindlinLaw>;

// A world's law with its derived constants (trivially copyable: a checkpoint stores it).
using ContactLaw = ContactLawList::Variant;

// What the registry knows of a law without its constants.
struct LawInfo {
  proto::ContactLaw id;
  std::string_view name;  // scene "law", `--set contact_law=NAME`
  std::span<const ContactParameter* const> parameters;
};
const LawInfo& law_info(proto::ContactLaw id);
std::span<const LawInfo> all_laws();
// The law of this name (scene "law", `--set contact_law=NAME`), if there is one, and the
// names of all laws, comma-separated, for messages.
std::optional<proto::ContactLaw> law_by_name(std::string_view name);
std::string law_names();

// The one validator, for scene files and jobs alike: the parameters the chosen law reads,
// against their ranges, then what the law needs on top (Law::check: Hertz-Mindlin's
// restitution is at least kMinimumHertzRestitution). Returns the first problem, its field
// named as in a scene file ("contact.k_n", scene_keys) or a JobSpec ("stiffness_kn");
// nullopt when all is well.
std::optional<ContactError> validate_contact(const ContactParameters& p, bool scene_keys);

// Derives the law's constants (validate first).
ContactLaw derive_contact_law(const ContactParameters& p);

// The collision time of the law that the step is a fraction of (SPEC §3: dt = t_col / n).
double collision_time(const ContactLaw& law);
// Whether two laws are the same law with the same constants, bit for bit (a checkpoint
// against its spec), and whether a law read back from bytes is one of the registry's with
// finite constants.
bool same_bits(const ContactLaw& a, const ContactLaw& b);
bool plausible(const ContactLaw& law);
// The law's friction (shared by every law) and its registry row.
double friction(const ContactLaw& law);
const LawInfo& law_info(const ContactLaw& law);

}  // namespace pileflow::dem
