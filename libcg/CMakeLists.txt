# libcg: one static library per module (folders src/<module>, include/cg/<module>), each with
# the modules it may use declared below, and the umbrella cg::cg that links them all.
#
# The layering is enforced by the compiler: a module (and whatever links it) sees an include
# tree, build/libcg/views/<module>/cg/, that holds only its own headers and those of the modules
# it depends on (directly or not), so `#include "cg/pd/..."` in density fails to compile.
#
#   core                              errors, configuration, geometry, units (no MPI)
#   parallel     core                 MPI helpers (the only module that includes <mpi.h>)
#   io           core                 HDF5, H5MD, LAMMPS dumps, provenance, atomic files
#   potential    io                   interatomic potentials, neighbour lists
#   md           potential parallel   embedded LAMMPS: runs and imports
#   density      potential parallel   probability densities, Hardy fields
#   body         density              the statistical / EAM / TDEP PD body
#   homogenize   body                 weighting functions
#   rescale      body                 horizon rescaling
#   pd           body                 the PD dynamics engine, PD stress, static solver
#   dispersion   body md              dispersion curves
#   export       pd rescale           LAMMPS tables and PERI data
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/cg/version.hpp @ONLY)

set(CG_MODULES "")
# cg_module(<name> [DEPS module...] [PUBLIC_LIBS lib...] [PRIVATE_LIBS lib...])
function(cg_module name)
  cmake_parse_arguments(M "" "" "DEPS;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  # The module's view: itself and everything below it.
  set(closure ${name})
  foreach(dep ${M_DEPS})
    get_property(dep_closure GLOBAL PROPERTY CG_CLOSURE_${dep})
    list(APPEND closure ${dep_closure})
  endforeach()
  list(REMOVE_DUPLICATES closure)
  set_property(GLOBAL PROPERTY CG_CLOSURE_${name} ${closure})
  set(view ${CMAKE_CURRENT_BINARY_DIR}/views/${name})
  file(REMOVE_RECURSE ${view})
  file(MAKE_DIRECTORY ${view}/cg)
  foreach(m ${closure})
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/include/cg/${m} ${view}/cg/${m} SYMBOLIC)
  endforeach()
  file(CREATE_LINK ${CMAKE_CURRENT_BINARY_DIR}/include/cg/version.hpp ${view}/cg/version.hpp SYMBOLIC)

  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${name}/*.cpp)
  add_library(cg_${name} STATIC ${sources})
  add_library(cg::${name} ALIAS cg_${name})
  set_target_properties(cg_${name} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(cg_${name} PUBLIC $<BUILD_INTERFACE:${view}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  list(TRANSFORM M_DEPS PREPEND cg_ OUTPUT_VARIABLE dep_targets)
  target_link_libraries(cg_${name} PUBLIC ${dep_targets} ${M_PUBLIC_LIBS} PRIVATE ${M_PRIVATE_LIBS})
  target_compile_options(cg_${name} PRIVATE ${CG_WARNINGS})
  set(CG_MODULES ${CG_MODULES} ${name} PARENT_SCOPE)
endfunction()

cg_module(core PUBLIC_LIBS Eigen3::Eigen Threads::Threads PRIVATE_LIBS toml11::toml11)
cg_module(parallel DEPS core PUBLIC_LIBS MPI::MPI_CXX)
cg_module(io DEPS core PUBLIC_LIBS ${CG_HDF5_LIBRARIES} PRIVATE_LIBS OpenSSL::Crypto ZLIB::ZLIB)
target_include_directories(cg_io SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS})
cg_module(potential DEPS io)
cg_module(md DEPS potential parallel PUBLIC_LIBS ${CMAKE_DL_LIBS})
# LAMMPS: its headers only; md/lammps_session.cpp loads liblammps with dlopen when a session
# starts (the tools do not load it at start-up).
target_include_directories(cg_md SYSTEM PUBLIC $<TARGET_PROPERTY:LAMMPS::lammps,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(cg_md PUBLIC $<TARGET_PROPERTY:LAMMPS::lammps,INTERFACE_COMPILE_DEFINITIONS>)
cg_module(density DEPS potential parallel PUBLIC_LIBS OpenMP::OpenMP_CXX)
cg_module(body DEPS density PUBLIC_LIBS OpenMP::OpenMP_CXX)
cg_module(homogenize DEPS body PRIVATE_LIBS PkgConfig::FFTW3 OpenMP::OpenMP_CXX)
cg_module(rescale DEPS body)
cg_module(pd DEPS body PUBLIC_LIBS OpenMP::OpenMP_CXX)
cg_module(dispersion DEPS body md PRIVATE_LIBS PkgConfig::FFTW3 GSL::gsl)
cg_module(export DEPS pd rescale)

# pd: the hot bond loops vectorize only without errno/trapping semantics for sqrt and division
# and with reassociation of their sums
# (those flags cannot be set by a pragma). Affects only these files. The AVX-512 one also asks for
# 512-bit vectors (GCC otherwise prefers 256-bit ones).
set_source_files_properties(src/pd/kernels_generic.cpp src/pd/kernels_avx2.cpp src/pd/kernels_avx512.cpp
  PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-fassociative-math;-fno-signed-zeros")
set_property(SOURCE src/pd/kernels_avx512.cpp APPEND PROPERTY COMPILE_OPTIONS
  "-mprefer-vector-width=512")

# The umbrella: every module (what tests, benchmarks and outside projects link).
add_library(cg INTERFACE)
add_library(cg::cg ALIAS cg)
list(TRANSFORM CG_MODULES PREPEND cg_ OUTPUT_VARIABLE CG_MODULE_TARGETS)
target_link_libraries(cg INTERFACE ${CG_MODULE_TARGETS})
set(CG_MODULES ${CG_MODULES} PARENT_SCOPE)

install(TARGETS cg ${CG_MODULE_TARGETS} EXPORT cgTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/cg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/cg/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cg)
