// The contact model registry: one table per category (normal, tangential, rolling), mapping the
// scene's oneof keyword to a factory. This is the one place a new model is listed.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "contact.hpp"

namespace quicksand::dem::v1 {
class ContactModel;
}

namespace qs::dem {

struct ContactLaw {
  std::unique_ptr<NormalModel> normal;
  std::unique_ptr<TangentialModel> tangential;
  std::unique_ptr<RollingModel> rolling;
};

// Builds the models the scene selects (defaults: hertz, mindlin, none). `where` locates the
// contact section for errors.
ContactLaw make_contact_law(const quicksand::dem::v1::ContactModel& cfg, const std::string& where);

// The keywords of each category, for "did you mean" and docs.
std::vector<std::string> normal_keywords();
std::vector<std::string> tangential_keywords();
std::vector<std::string> rolling_keywords();

}  // namespace qs::dem
