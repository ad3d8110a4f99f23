add_executable(cfd_node main.cpp)
target_link_libraries(cfd_node PRIVATE qs_common)
