# Benchmarks: built with the tree, run by hand (timing is never asserted, so none is a test).
add_executable(exchange_bench exchange_bench.cpp)
target_link_libraries(exchange_bench PRIVATE qs_coordinator)
add_executable(cfd_cavity_bench cfd_cavity_bench.cpp)
target_link_libraries(cfd_cavity_bench PRIVATE qs_cfd)
