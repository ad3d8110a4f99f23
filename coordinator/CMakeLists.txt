# The coordinator links the node SDK, the protocol, scene and journal schemas, and the analyses
# (observers, which use the closures library): no solver code (tests/integration/seam_test.cpp
# checks the link line and the binary's symbols).
add_library(qs_coordinator STATIC
  src/scene.cpp src/process.cpp src/session.cpp src/acceleration.cpp src/iterated_data.cpp src/exchange.cpp src/scheme_explicit.cpp src/scheme_implicit.cpp src/replay_compare.hpp src/swap_scene.cpp src/swap_compare.cpp src/run_dir.cpp src/run.cpp src/analyse.cpp src/journal_budget.cpp src/cli.cpp)
target_include_directories(qs_coordinator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(qs_coordinator PUBLIC qs_common qs_analysis qs_preflight Eigen3::Eigen nlohmann_json::nlohmann_json)
add_executable(coordinator src/main.cpp)
target_link_libraries(coordinator PRIVATE qs_coordinator)
add_executable(replay_node src/replay_node.cpp)
target_link_libraries(replay_node PRIVATE qs_common)
