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
target_link_libraries(config_test PRIVATE qs_dem_proto)  # a node-side override test uses dem_node's schema
qs_test(fields_test unit unit/fields_test.cpp)
qs_test(transport_test unit unit/transport_test.cpp)
qs_test(journal_test unit unit/journal_test.cpp)
qs_test(node_sdk_test unit unit/node_sdk_test.cpp)
qs_test(iterated_data_test unit unit/iterated_data_test.cpp)
qs_test(swap_compare_test unit unit/swap_compare_test.cpp)
qs_test(preflight_test unit unit/preflight_test.cpp)
qs_test(two_mass_test validation validation/two_mass_test.cpp)
qs_test(coupling_order_test validation validation/coupling_order_test.cpp)
qs_test(coordinator_test integration integration/coordinator_test.cpp)
qs_test(replay_test integration integration/replay_test.cpp)
qs_test(swap_test integration integration/swap_test.cpp)
qs_test(seam_test integration integration/seam_test.cpp)
qs_test(active_models_test integration integration/active_models_test.cpp)
qs_test(analyse_test integration integration/analyse_test.cpp)
qs_test(journal_budget_test integration integration/journal_budget_test.cpp)
qs_test(faults_test integration integration/faults_test.cpp)
qs_test(python_node_test integration integration/python_node_test.cpp)
qs_test(lammps_node_test integration integration/lammps_node_test.cpp)
target_compile_definitions(lammps_node_test PRIVATE QS_HAVE_LAMMPS=$<BOOL:${QS_HAVE_LAMMPS}>)  # lammps_dem_node/
if(QS_HAVE_LAMMPS)  # the plan library needs the node's schema, built with the node
  qs_test(lammps_plan_test unit unit/lammps_plan_test.cpp)
  target_link_libraries(lammps_plan_test PRIVATE qs_lammps_plan)
endif()
target_compile_definitions(python_node_test PRIVATE QS_PYTHON_NODE=$<BOOL:${QS_PYTHON_NODE}>)  # examples/python_oscillator
qs_test(golden_test regression regression/golden_test.cpp)
qs_test(dem_node_test integration integration/dem_node_test.cpp)
qs_test(cfd_node_test integration integration/cfd_node_test.cpp)
qs_test(settling_test validation validation/settling_test.cpp)
qs_test(consolidation_test validation validation/consolidation_test.cpp)
# The hard cases of issue 18 (docs/benchmarks.md): validation tests (each under a minute, so in the
# default run) that also answer to their own label, `ctest -L stability`.
qs_test(stability_test "validation;stability" validation/stability_test.cpp)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/unit/acceleration_test.cpp)
  qs_test(acceleration_test unit unit/acceleration_test.cpp)
  target_link_libraries(acceleration_test PRIVATE SUNDIALS::kinsol SUNDIALS::nvecserial)
endif()

# Solver tests: one program per file, tests/unit/<prefix>_*_test.cpp and
# tests/validation/<prefix>_*_test.cpp, linked with the solver's library.
function(qs_solver_tests prefix library)
  foreach(label unit validation)
    file(GLOB files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/${prefix}_*_test.cpp)
    foreach(f ${files})
      get_filename_component(n ${f} NAME_WE)
      qs_test(${n} ${label} ${f})
      target_link_libraries(${n} PRIVATE ${library})
    endforeach()
  endforeach()
endfunction()
qs_solver_tests(closures qs_closures)
qs_solver_tests(dem qs_dem)
qs_solver_tests(cfd qs_cfd)

# The sand pile's smoke scenes from the hopper to the profile (issue #17, docs/sandpile.md): the study
# script runs each, measures it from the nodes' files and exits 1 unless the pile is at rest (largest
# grain speed below 1e-3 m/s) and the base carries its weight (buoyant in water) within 2 %.
foreach(kind dry wet)
  add_test(NAME sandpile_smoke_${kind}_test
           COMMAND ${QS_PYTHON3} ${CMAKE_SOURCE_DIR}/tools/sandpile_study.py --smoke ${kind} --no-plots
                   --build-dir ${CMAKE_BINARY_DIR} --out ${CMAKE_BINARY_DIR}/test-out/sandpile_smoke_${kind})
  set_tests_properties(sandpile_smoke_${kind}_test PROPERTIES LABELS integration TIMEOUT 600)
endforeach()
