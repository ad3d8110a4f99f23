// dem_node: the DEM role of quicksand. This build speaks the protocol (it connects, and answers
// with an Error that says why) but has no discrete element (particle) physics yet: that is issue #3. Until
// then, scenes use the test solver examples/oscillator_node in this role.
#include "quicksand/error.hpp"
#include "quicksand/node.hpp"

namespace {

std::unique_ptr<qs::Node> make(const qs::NodeArgs& args, const std::string& /*scene_text*/) {
  throw qs::ConfigError(
      args.config_path,
      "dem_node cannot run this scene: this build has no discrete element (particle) physics yet",
      "dem_node runs physics scenes once issue #3 lands",
      "to test the coupling framework, set dem.launch.program to oscillator_node "
      "(see configs/oscillators/)");
}

}  // namespace

int main(int argc, char** argv) {
  return qs::node_main(argc, argv, "dem_node", &make);
}
