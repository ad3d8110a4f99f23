cmake_minimum_required(VERSION 3.25)
project(quicksand VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(QS_WERROR "Treat warnings as errors" OFF)
set(QS_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined")

add_compile_options(-Wall -Wextra -Wpedantic)
if(QS_WERROR)
  add_compile_options(-Werror)
endif()
if(QS_SANITIZE)
  add_compile_options(-fsanitize=${QS_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${QS_SANITIZE})
endif()

find_package(Protobuf REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED COMPONENTS kinsol nvecserial)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

# ---- proto: versioned packages, generated at the edges ------------------------------------
# One library per schema owner: the protocol, scene and journal schemas (qs_proto, which the SDK
# and the coordinator use), and each node's settings schema (qs_<node>_proto, its node's only).
set(QS_GEN ${CMAKE_BINARY_DIR}/gen)
# qs_proto_library(TARGET ROOT NAME...): generates ROOT/NAME.proto into QS_GEN.
function(qs_proto_library target root)
  set(srcs)
  set(hdrs)
  foreach(name ${ARGN})
    set(src ${root}/${name}.proto)
    add_custom_command(
      OUTPUT ${QS_GEN}/${name}.pb.cc ${QS_GEN}/${name}.pb.h
      COMMAND ${CMAKE_COMMAND} -E make_directory ${QS_GEN}
      COMMAND protobuf::protoc --cpp_out=${QS_GEN} -I ${root} ${src}
      DEPENDS ${src} protobuf::protoc
      COMMENT "protoc ${name}.proto"
      VERBATIM)
    list(APPEND srcs ${QS_GEN}/${name}.pb.cc)
    list(APPEND hdrs ${QS_GEN}/${name}.pb.h)
  endforeach()
  add_library(${target} STATIC ${srcs} ${hdrs})
  target_include_directories(${target} SYSTEM PUBLIC ${QS_GEN})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf)
  # generated code is not ours to warn about
  target_compile_options(${target} PRIVATE -w)
endfunction()
qs_proto_library(qs_proto ${CMAKE_SOURCE_DIR}/proto
                 quicksand/config/v1/scene quicksand/wire/v1/messages quicksand/journal/v1/journal)
qs_proto_library(qs_dem_proto ${CMAKE_SOURCE_DIR}/proto quicksand/dem/v1/dem)
qs_proto_library(qs_cfd_proto ${CMAKE_SOURCE_DIR}/proto quicksand/cfd/v1/cfd)

# ---- common: the node SDK ----------------------------------------------------------------
add_library(qs_common STATIC
  common/src/error.cpp common/src/log.cpp common/src/hash.cpp common/src/buffer.cpp
  common/src/transport_zmq.cpp common/src/transport_memory.cpp common/src/fields.cpp
  common/src/wire_codec.cpp common/src/config.cpp common/src/node.cpp common/src/journal.cpp common/src/output_files.cpp
  common/src/shm.cpp)
target_include_directories(qs_common PUBLIC ${CMAKE_SOURCE_DIR}/common/include)
target_link_libraries(qs_common PUBLIC qs_proto fmt::fmt PkgConfig::ZMQ Threads::Threads)
target_compile_definitions(qs_common PUBLIC QS_VERSION="${PROJECT_VERSION}")

# The solvers' and the closures' hot loops are built for the build machine's generation when it
# has it (x86-64-v3: AVX2, FMA; every x86 server since 2013).
include(CheckCXXSourceRuns)
set(CMAKE_REQUIRED_FLAGS "-march=x86-64-v3")
check_cxx_source_runs("int main() { return __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") ? 0 : 1; }"
                      QS_HOST_X86_64_V3)
unset(CMAKE_REQUIRED_FLAGS)
option(QS_DEM_NATIVE "build the solvers for x86-64-v3 when the build machine runs it" ON)

# ---- closures: laws that a node and an analysis both use (drag laws, Hertz, cell fields) ------
file(GLOB QS_CLOSURES_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/closures/src/*/*.cpp)
add_library(qs_closures STATIC ${QS_CLOSURES_SOURCES})
target_include_directories(qs_closures PUBLIC ${CMAKE_SOURCE_DIR}/closures/include)
target_link_libraries(qs_closures PUBLIC qs_common)
# The same floating-point rules as the solvers (docs/decisions.md): no FMA contraction, and the
# instruction set the DEM's drag loop was built with before the laws moved here.
target_compile_options(qs_closures PRIVATE -O3 -ffp-contract=off -fno-math-errno)
if(QS_DEM_NATIVE AND QS_HOST_X86_64_V3)
  target_compile_options(qs_closures PRIVATE -march=x86-64-v3)
endif()

# ---- analysis: the benchmark analyses, observers of a run's exchanged messages ----------------
add_library(qs_analysis STATIC analysis/analysis.cpp)
target_include_directories(qs_analysis PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(qs_analysis PUBLIC qs_common qs_closures nlohmann_json::nlohmann_json)

# ---- preflight: the guard of a coupled run's stability, from the nodes' reports ----------------
add_library(qs_preflight STATIC preflight/preflight.cpp)
target_include_directories(qs_preflight PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(qs_preflight PUBLIC qs_common qs_closures)

add_subdirectory(coordinator)
add_subdirectory(examples/oscillator_node)
add_subdirectory(examples/python_oscillator)
add_subdirectory(dem_node)
add_subdirectory(cfd_node)
add_subdirectory(lammps_dem_node)

enable_testing()
add_subdirectory(tests)
add_subdirectory(bench)
