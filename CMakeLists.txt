cmake_minimum_required(VERSION 3.25)
project(cg VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Statistical coarse-graining of atomistics into peridynamics")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CG_BUILD_TESTS "Build the test suite" ON)
option(CG_WERROR "Treat warnings in our code as errors" OFF)
option(CG_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; preset fuzz) instead of the suite" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(CgVersion)

# Dependencies: all from the OS's packages (see tools/install-deps.sh).
find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(LAMMPS REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
# Start-up time: the OS's shared libhdf5 pulls in ~35 more shared libraries (its ros3 driver
# links libcurl, GnuTLS, Kerberos, LDAP, ...): ~14 ms of dynamic loading for every tool run and
# test process. The static archive of the same package (libhdf5-dev) needs only zlib and szip.
option(CG_HDF5_STATIC "link HDF5's static archive (faster start-up of every tool)" ON)
set(CG_HDF5_LIBRARIES ${HDF5_C_LIBRARIES})
if(CG_HDF5_STATIC)
  list(GET HDF5_C_LIBRARIES 0 _cg_hdf5_first)
  get_filename_component(_cg_hdf5_dir "${_cg_hdf5_first}" DIRECTORY)
  if(EXISTS "${_cg_hdf5_dir}/libhdf5.a")
    find_library(CG_SZ_LIBRARY NAMES sz REQUIRED)
    set(CG_HDF5_LIBRARIES "${_cg_hdf5_dir}/libhdf5.a" ${CG_SZ_LIBRARY} ZLIB::ZLIB ${CMAKE_DL_LIBS} m)
    message(STATUS "HDF5: static ${_cg_hdf5_dir}/libhdf5.a")
  else()
    message(STATUS "HDF5: no static archive next to ${_cg_hdf5_first}; linking the shared library")
  endif()
endif()
find_package(GSL REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CLI11 REQUIRED)
find_package(toml11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)

# -Wshadow=local and -Wno-restrict are GCC's (clang, used by the tsan and fuzz presets, does not
# know them); no -Wrestrict because GCC 12 reports false positives inside std::string (GCC PR
# 105329). The list keeps one order so that a GCC build's command lines do not change.
set(CG_GCC_ONLY_SHADOW)
set(CG_GCC_ONLY_RESTRICT)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(CG_GCC_ONLY_SHADOW -Wshadow=local)
  set(CG_GCC_ONLY_RESTRICT -Wno-restrict)
endif()
set(CG_WARNINGS -Wall -Wextra -Wpedantic ${CG_GCC_ONLY_SHADOW} -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
    -Woverloaded-virtual -Wnull-dereference ${CG_GCC_ONLY_RESTRICT})
if(CG_WERROR)
  list(APPEND CG_WARNINGS -Werror)
endif()

add_subdirectory(libcg)
add_subdirectory(tools)
add_subdirectory(benchmarks)  # programs built on demand (EXCLUDE_FROM_ALL)

if(CG_FUZZ)
  add_subdirectory(tests/fuzz)
elseif(CG_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# Installation: tools, headers, and an exported package for find_package(cg).
include(CMakePackageConfigHelpers)
install(EXPORT cgTargets NAMESPACE cg:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cg)
configure_package_config_file(cmake/cgConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/cgConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cg)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/cgConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/cgConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/cgConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cg)
