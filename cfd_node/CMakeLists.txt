# qs_cfd: the fluid solver as a library (grid, projection, pressure solver, VOF, particle mapping,
# outputs, the node adapter); cfd_node is its thin main. Sources are globbed by folder so that a new
# model file needs no edit here (src/*/registry.cpp lists the models of a category).
file(GLOB QS_CFD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
add_library(qs_cfd STATIC ${QS_CFD_SOURCES})
target_include_directories(qs_cfd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(qs_cfd PUBLIC qs_common qs_cfd_proto Eigen3::Eigen)
# Same floating-point rules as the DEM solver (docs/decisions.md): -O3, no FMA contraction, so
# results do not depend on the instruction set; x86-64-v3 when the build machine runs it.
target_compile_options(qs_cfd PRIVATE -O3 -ffp-contract=off -fno-math-errno)
target_compile_options(qs_cfd PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overflow>)
if(QS_DEM_NATIVE AND QS_HOST_X86_64_V3)
  target_compile_options(qs_cfd PRIVATE -march=x86-64-v3)
endif()

add_executable(cfd_node main.cpp)
target_link_libraries(cfd_node PRIVATE qs_cfd)
