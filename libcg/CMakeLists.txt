# libcg: one library, modules as folders (core, io, potential, md, density, body, homogenize,
# rescale, pd, dispersion, export). Every .cpp under src/ belongs to it.
file(GLOB_RECURSE CG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(cg ${CG_SOURCES})
add_library(cg::cg ALIAS cg)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/cg/version.hpp @ONLY)
target_include_directories(cg PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(cg SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS})
# LAMMPS: its headers only; md/lammps_session.cpp loads liblammps with dlopen when a session
# starts (the tools do not load it at start-up).
target_include_directories(cg SYSTEM PUBLIC $<TARGET_PROPERTY:LAMMPS::lammps,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(cg PUBLIC $<TARGET_PROPERTY:LAMMPS::lammps,INTERFACE_COMPILE_DEFINITIONS>)
target_link_libraries(cg
  PUBLIC Eigen3::Eigen MPI::MPI_CXX ${CMAKE_DL_LIBS} ${CG_HDF5_LIBRARIES} GSL::gsl PkgConfig::FFTW3
         OpenMP::OpenMP_CXX Threads::Threads
  PRIVATE toml11::toml11 OpenSSL::Crypto ZLIB::ZLIB)
target_compile_options(cg PRIVATE ${CG_WARNINGS})
set_target_properties(cg PROPERTIES POSITION_INDEPENDENT_CODE ON)
install(TARGETS cg EXPORT cgTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/cg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/cg/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cg)
# pd: the hot bond loops vectorize only without errno/trapping semantics for sqrt and division
# and with reassociation of their sums
# (those flags cannot be set by a pragma). Affects only these files. The AVX-512 one also asks for
# 512-bit vectors (GCC otherwise prefers 256-bit ones).
set_source_files_properties(src/pd/kernels_generic.cpp src/pd/kernels_avx2.cpp src/pd/kernels_avx512.cpp
  PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-fassociative-math;-fno-signed-zeros")
set_property(SOURCE src/pd/kernels_avx512.cpp APPEND PROPERTY COMPILE_OPTIONS "-mprefer-vector-width=512")
