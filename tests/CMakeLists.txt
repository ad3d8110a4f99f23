# CTest labels: unit, integration, validation, regression; long runs are also labelled "slow"
# and left out of the default run (tools/test.sh), see docs/user-guide.md.
function(qs_test name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE qs_coordinator qs_oscillator GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE QS_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                                             QS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "${label}")
endfunction()

qs_test(config_test unit unit/config_test.cpp)
qs_test(fields_test unit unit/fields_test.cpp)
qs_test(transport_test unit unit/transport_test.cpp)
qs_test(journal_test unit unit/journal_test.cpp)
qs_test(node_sdk_test unit unit/node_sdk_test.cpp)
qs_test(two_mass_test validation validation/two_mass_test.cpp)
qs_test(coupling_order_test validation validation/coupling_order_test.cpp)
qs_test(coordinator_test integration integration/coordinator_test.cpp)
qs_test(replay_test integration integration/replay_test.cpp)
qs_test(faults_test integration integration/faults_test.cpp)
qs_test(golden_test regression regression/golden_test.cpp)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/unit/acceleration_test.cpp)
  qs_test(acceleration_test unit unit/acceleration_test.cpp)
  target_link_libraries(acceleration_test PRIVATE SUNDIALS::kinsol SUNDIALS::nvecserial)
endif()
