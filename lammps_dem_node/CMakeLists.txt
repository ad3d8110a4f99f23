# lammps_dem_node: a DEM node on LAMMPS's C library interface (Debian's liblammps-dev, GPL-2), a
# separate program; nothing else links LAMMPS. Built only when pkg-config finds liblammps and MPI
# is there (tools/lammps-deps.sh installs both); QS_HAVE_LAMMPS tells the tests.
pkg_check_modules(LAMMPS IMPORTED_TARGET liblammps)
# MPI's C interface, as Debian's liblammps0 is built with it (OpenMPI; pkg-config mpi-c).
pkg_check_modules(MPIC IMPORTED_TARGET mpi-c)
if(NOT LAMMPS_FOUND OR NOT MPIC_FOUND)
  message(STATUS "lammps_dem_node: not built (liblammps-dev or MPI missing; tools/lammps-deps.sh installs them)")
  set(QS_HAVE_LAMMPS OFF PARENT_SCOPE)
  return()
endif()
set(QS_HAVE_LAMMPS ON PARENT_SCOPE)
qs_proto_library(qs_lammps_proto ${CMAKE_CURRENT_SOURCE_DIR} lammps)
add_library(qs_lammps_plan STATIC src/plan.cpp)
target_include_directories(qs_lammps_plan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(qs_lammps_plan PUBLIC qs_common qs_closures qs_lammps_proto)
add_executable(lammps_dem_node main.cpp src/engine.cpp src/lammps_node.cpp)
# OMPI_SKIP_MPICXX: the C interface only (OpenMPI's C++ bindings need libmpi_cxx).
target_compile_definitions(lammps_dem_node PRIVATE LAMMPS_LIB_MPI OMPI_SKIP_MPICXX)
target_link_libraries(lammps_dem_node PRIVATE qs_lammps_plan PkgConfig::LAMMPS PkgConfig::MPIC)
