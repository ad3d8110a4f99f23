// The drag laws, one line each (drag.hpp describes them).
#include "quicksand/closures/drag.hpp"

namespace qs::closures {

std::unique_ptr<DragLaw> make_stokes_drag();
std::unique_ptr<DragLaw> make_schiller_naumann_drag();
std::unique_ptr<DragLaw> make_dallavalle_drag();
std::unique_ptr<DragLaw> make_di_felice_drag();
std::unique_ptr<DragLaw> make_di_felice_a_drag();
std::unique_ptr<DragLaw> make_ergun_wen_yu_drag();
std::unique_ptr<DragLaw> make_beetstra_drag();

namespace {
struct Entry {
  const char* name;
  std::unique_ptr<DragLaw> (*make)();
};
constexpr Entry kLaws[] = {
    {"stokes", &make_stokes_drag},
    {"schiller_naumann", &make_schiller_naumann_drag},
    {"dallavalle", &make_dallavalle_drag},
    {"di_felice", &make_di_felice_drag},
    {"di_felice_a", &make_di_felice_a_drag},
    {"ergun_wen_yu", &make_ergun_wen_yu_drag},
    {"beetstra", &make_beetstra_drag},
};
}  // namespace

std::unique_ptr<DragLaw> make_drag_law(const std::string& name) {
  for (const auto& e : kLaws)
    if (name == e.name) return e.make();
  return nullptr;
}

std::vector<std::string> drag_law_names() {
  std::vector<std::string> out;
  for (const auto& e : kLaws) out.emplace_back(e.name);
  return out;
}

}  // namespace qs::closures
