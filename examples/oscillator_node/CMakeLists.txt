# The oscillator test node's settings schema is its own (oscillator.proto, quicksand.oscillator.v1).
qs_proto_library(qs_oscillator_proto ${CMAKE_CURRENT_SOURCE_DIR} oscillator)
add_library(qs_oscillator STATIC two_mass.cpp oscillator_node.cpp)
target_include_directories(qs_oscillator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qs_oscillator PUBLIC qs_common qs_oscillator_proto)
add_executable(oscillator_node main.cpp)
target_link_libraries(oscillator_node PRIVATE qs_oscillator)
