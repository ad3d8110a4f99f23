// cfd_node: the CFD role of quicksand. This build speaks the protocol (it connects, and answers
// with an Error that says why) but has no locally averaged Navier-Stokes (fluid) physics yet: that is issue
// #4. Until then, scenes use the test solver examples/oscillator_node in this role.
#include "quicksand/error.hpp"
#include "quicksand/node.hpp"

namespace {

std::unique_ptr<qs::Node> make(const qs::NodeArgs& args, const std::string& /*scene_text*/) {
  throw qs::ConfigError(
      args.config_path,
      "cfd_node cannot run this scene: this build has no locally averaged Navier-Stokes (fluid) physics yet",
      "cfd_node runs physics scenes once issue #4 lands",
      "to test the coupling framework, set cfd.launch.program to oscillator_node "
      "(see configs/oscillators/)");
}

}  // namespace

int main(int argc, char** argv) {
  return qs::node_main(argc, argv, "cfd_node", &make);
}
