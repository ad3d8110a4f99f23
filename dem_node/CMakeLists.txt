add_executable(dem_node main.cpp)
target_link_libraries(dem_node PRIVATE qs_common)
