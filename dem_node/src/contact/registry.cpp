#include "registry.hpp"

#include <fmt/format.h>

#include "constant_rolling.hpp"
#include "elastic_plastic_rolling.hpp"
#include "hertz_normal.hpp"
#include "hooke_normal.hpp"
#include "linear_tangential.hpp"
#include "mindlin_tangential.hpp"
#include "none_models.hpp"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"

namespace qs::dem {
namespace cfg = ::quicksand::dem::v1;

namespace {

bool exact(cfg::RestitutionMapping m) { return m == cfg::EXACT; }

template <class Msg, class Base>
struct Entry {
  int oneof_case;  // the proto oneof case number
  const char* keyword;
  std::unique_ptr<Base> (*make)(const Msg&, const std::string& where);
};

// ---- normal ----
const Entry<cfg::NormalModel, NormalModel> kNormal[] = {
    {cfg::NormalModel::kHertz, "hertz",
     [](const cfg::NormalModel& m, const std::string&) -> std::unique_ptr<NormalModel> {
       return std::make_unique<HertzNormal>(exact(m.hertz().restitution_mapping()), m.hertz().allow_attraction());
     }},
    {cfg::NormalModel::kHooke, "hooke",
     [](const cfg::NormalModel& m, const std::string& where) -> std::unique_ptr<NormalModel> {
       const auto& h = m.hooke();
       if (!(h.stiffness_n_per_m() > 0))
         throw ConfigError(where, fmt::format("contact.normal.hooke.stiffness_n_per_m is {}", h.stiffness_n_per_m()),
                           "a linear spring's stiffness is positive", "set stiffness_n_per_m > 0 (N/m)");
       return std::make_unique<HookeNormal>(h.stiffness_n_per_m(), exact(h.restitution_mapping()),
                                            h.allow_attraction());
     }},
};

// ---- tangential ----
const Entry<cfg::TangentialModel, TangentialModel> kTangential[] = {
    {cfg::TangentialModel::kNone, "none",
     [](const cfg::TangentialModel&, const std::string&) -> std::unique_ptr<TangentialModel> {
       return std::make_unique<NoTangential>();
     }},
    {cfg::TangentialModel::kMindlin, "mindlin",
     [](const cfg::TangentialModel&, const std::string&) -> std::unique_ptr<TangentialModel> {
       return std::make_unique<MindlinTangential>();
     }},
    {cfg::TangentialModel::kLinear, "linear",
     [](const cfg::TangentialModel& m, const std::string& where) -> std::unique_ptr<TangentialModel> {
       const double r = m.linear().stiffness_ratio() == 0 ? 2.0 / 7.0 : m.linear().stiffness_ratio();
       if (!(r > 0))
         throw ConfigError(where, fmt::format("contact.tangential.linear.stiffness_ratio is {}", r),
                           "k_t / k_n is positive", "leave it out (2/7) or set a positive ratio");
       return std::make_unique<LinearTangential>(r);
     }},
};

// ---- rolling ----
const Entry<cfg::RollingModel, RollingModel> kRolling[] = {
    {cfg::RollingModel::kNone, "none",
     [](const cfg::RollingModel&, const std::string&) -> std::unique_ptr<RollingModel> {
       return std::make_unique<NoRolling>();
     }},
    {cfg::RollingModel::kConstant, "constant",
     [](const cfg::RollingModel& m, const std::string&) -> std::unique_ptr<RollingModel> {
       const double w = m.constant().min_angular_velocity_rad_per_s();
       return std::make_unique<ConstantRolling>(w > 0 ? w : 1e-9);
     }},
    {cfg::RollingModel::kElasticPlastic, "elastic_plastic",
     [](const cfg::RollingModel& m, const std::string& where) -> std::unique_ptr<RollingModel> {
       const auto& e = m.elastic_plastic();
       const double f = e.stiffness_factor() == 0 ? 1.0 : e.stiffness_factor();
       const double eta = e.has_damping_ratio() ? e.damping_ratio() : 0.3;
       if (!(f > 0) || !(eta >= 0))
         throw ConfigError(where, fmt::format("contact.rolling.elastic_plastic has stiffness_factor {} and damping_ratio {}", f, eta),
                           "the rolling stiffness factor is positive and the damping ratio not negative",
                           "leave them out for the defaults (1 and 0.3)");
       return std::make_unique<ElasticPlasticRolling>(f, eta);
     }},
};

template <class Msg, class Base, std::size_t N>
std::unique_ptr<Base> build(const Entry<Msg, Base> (&table)[N], const Msg& m, int which, int fallback,
                            const std::string& where) {
  const int c = which == 0 ? fallback : which;
  for (const auto& e : table)
    if (e.oneof_case == c) return e.make(m, where);
  throw std::logic_error("contact registry: a model in the schema is missing from its table");
}

template <class T, std::size_t N>
std::vector<std::string> keywords(const T (&table)[N]) {
  std::vector<std::string> out;
  for (const auto& e : table) out.push_back(e.keyword);
  return out;
}

}  // namespace

ContactLaw make_contact_law(const cfg::ContactModel& c, const std::string& where) {
  ContactLaw law;
  law.normal = build(kNormal, c.normal(), c.normal().model_case(), cfg::NormalModel::kHertz, where);
  law.tangential = build(kTangential, c.tangential(), c.tangential().model_case(), cfg::TangentialModel::kMindlin, where);
  law.rolling = build(kRolling, c.rolling(), c.rolling().model_case(), cfg::RollingModel::kNone, where);
  if (law.rolling->active() && !law.tangential->active() &&
      c.rolling().model_case() == cfg::RollingModel::kElasticPlastic)
    throw ConfigError(where, "contact.rolling.elastic_plastic with contact.tangential.none",
                      "the type C rolling spring's stiffness is k_r = f k_t R*^2, so it needs a tangential spring",
                      "choose tangential { mindlin {} } or tangential { linear {} }, or rolling { constant {} }");
  return law;
}

std::vector<std::string> normal_keywords() { return keywords(kNormal); }
std::vector<std::string> tangential_keywords() { return keywords(kTangential); }
std::vector<std::string> rolling_keywords() { return keywords(kRolling); }

}  // namespace qs::dem
