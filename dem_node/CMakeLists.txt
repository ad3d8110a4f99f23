# qs_dem: the DEM solver as a library (models, neighbour search, walls, insertion, outputs, the
# node adapter); dem_node is its thin main. Sources are globbed by folder so that a new model file
# needs no edit here (the registry tables in src/*/registry.cpp are where a model is listed).
file(GLOB QS_DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
add_library(qs_dem STATIC ${QS_DEM_SOURCES})
target_include_directories(qs_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(qs_dem PUBLIC qs_common qs_closures qs_dem_proto)
# The solver's hot loops: -O3, and the instruction set of the build machine's generation when it
# has it (QS_HOST_X86_64_V3, checked in the top CMakeLists.txt); sqrt without errno (nobody reads
# it). No fused multiply-adds are formed (-ffp-contract=off), so results do not depend on the
# instruction set (docs/decisions.md).
target_compile_options(qs_dem PRIVATE -O3 -ffp-contract=off -fno-math-errno)
# gcc 12 reports a false -Wstringop-overflow inside fmt/core.h at -O3 with the sanitizers on.
target_compile_options(qs_dem PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overflow>)
if(QS_DEM_NATIVE AND QS_HOST_X86_64_V3)
  target_compile_options(qs_dem PRIVATE -march=x86-64-v3)
endif()

add_executable(dem_node main.cpp)
target_link_libraries(dem_node PRIVATE qs_dem)
