#include "core/dem/contact_law.h"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace pileflow::dem {
namespace {

template <class... Laws>
constexpr std::array<LawInfo, sizeof...(Laws)> registry(LawList<Laws...>) {
  return {LawInfo{Laws::kId, Laws::kName, Laws::kParameters}...};
}
constexpr auto kLaws = registry(ContactLawList{});

std::string number_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

template <class... Laws>
std::optional<ContactError> law_check(const ContactParameters& p, bool scene_keys, LawList<Laws...>) {
  std::optional<ContactError> out;
  ((p.law == Laws::kId && !out ? (void)(out = Laws::check(p, scene_keys)) : (void)0), ...);
  return out;
}

template <class... Laws>
ContactLaw derive(const ContactParameters& p, LawList<Laws...>) {
  ContactLaw out;
  ((p.law == Laws::kId ? (void)(out = Laws::derive(p)) : (void)0), ...);
  return out;
}

}  // namespace

std::span<const LawInfo> all_laws() { return kLaws; }

const LawInfo& law_info(proto::ContactLaw id) {
  for (const LawInfo& info : kLaws) {
    if (info.id == id) return info;
  }
  return kLaws.front();  // not reached: validate_contact refuses unknown ids
}

const LawInfo& law_info(const ContactLaw& law) {
  return std::visit([](const auto& l) -> const LawInfo& { return law_info(std::decay_t<decltype(l)>::kId); }, law);
}

std::string law_names() {
  std::string names;
  for (const LawInfo& info : kLaws) names += (names.empty() ? "" : ", ") + std::string(info.name);
  return names;
}

std::optional<proto::ContactLaw> law_by_name(std::string_view name) {
  for (const LawInfo& info : kLaws) {
    if (info.name == name) return info.id;
  }
  return std::nullopt;
}

std::optional<ContactError> validate_contact(const ContactParameters& p, bool scene_keys) {
  const LawInfo* info = nullptr;
  for (const LawInfo& candidate : kLaws) {
    if (candidate.id == p.law) info = &candidate;
  }
  if (info == nullptr) {
    return ContactError{scene_keys ? "contact.law" : "contact_law", std::to_string(static_cast<int>(p.law)),
                        "one of " + law_names()};
  }
  for (const ContactParameter* rule : info->parameters) {
    const double v = p.*(rule->member);
    const bool ok = std::isfinite(v) && (rule->lo_open ? v > rule->lo : v >= rule->lo) &&
                    (rule->hi_open ? v < rule->hi : v <= rule->hi);
    if (!ok) {
      return ContactError{scene_keys ? std::string("contact.") + rule->scene_key : std::string(rule->spec_field),
                          number_text(v),
                          std::string(rule->lo_open ? "(" : "[") + number_text(rule->lo) + ", " +
                              number_text(rule->hi) + (rule->hi_open ? ")" : "]")};
    }
  }
  auto extra = law_check(p, scene_keys, ContactLawList{});
  if (extra && scene_keys) extra->field = "contact." + extra->field;
  return extra;
}

ContactLaw derive_contact_law(const ContactParameters& p) { return derive(p, ContactLawList{}); }

double collision_time(const ContactLaw& law) {
  return std::visit([](const auto& l) { return l.collision_time; }, law);
}

bool same_bits(const ContactLaw& a, const ContactLaw& b) {
  if (a.index() != b.index()) return false;
  return std::visit(
      [&](const auto& law) {
        using Law = std::decay_t<decltype(law)>;
        return std::memcmp(&law, &std::get<Law>(b), sizeof(Law)) == 0;
      },
      a);
}

bool plausible(const ContactLaw& law) {
  if (law.index() >= std::variant_size_v<ContactLaw>) return false;
  const double t_col = collision_time(law), mu = friction(law);
  return std::isfinite(t_col) && t_col > 0.0 && std::isfinite(mu) && mu >= 0.0;
}

double friction(const ContactLaw& law) {
  return std::visit([](const auto& l) { return l.friction; }, law);
}

}  // namespace pileflow::dem
