# Fuzz targets (one LLVMFuzzerTestOneInput per fuzz_<name>.cpp) for the readers of files other
# programs write. With CG_FUZZ (clang; preset "fuzz", scripts in tests/fuzz/run.sh) each is a
# libFuzzer binary fuzz_<name> with address and undefined-behaviour sanitizers; in every other
# build it is a replay binary run by the suite over tests/fuzz/corpus/<name> (seconds).
file(GLOB CG_FUZZ_TARGETS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
# The fuzz preset compiles libcg at -O1 without instrumentation (instrumenting all of it was too
# slow to build on a shared 2-core machine: 7% in 25 min) except the sources that parse what the
# targets feed in: those get coverage feedback (fuzzer-no-link) and address + undefined-behaviour
# checks. The rest still runs under ASan's allocator and interceptors (leaks, double frees, bad
# memcpy/strlen).
set(CG_FUZZ_INSTRUMENTED
    core/config.cpp core/error.cpp core/geometry.cpp core/units.cpp io/lammps_dump.cpp md/spec.cpp
    potential/potential.cpp potential/pair_styles.cpp potential/eam.cpp potential/lammps_commands.cpp
    pd/body.cpp pd/run.cpp pd/models.cpp body/body_model.cpp)
set(CG_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
if(CG_FUZZ)
  foreach(f ${CG_FUZZ_INSTRUMENTED})
    if(NOT EXISTS ${PROJECT_SOURCE_DIR}/libcg/src/${f})
      message(FATAL_ERROR "tests/fuzz: CG_FUZZ_INSTRUMENTED names a missing source libcg/src/${f}")
    endif()
    set_property(SOURCE ${PROJECT_SOURCE_DIR}/libcg/src/${f} DIRECTORY ${PROJECT_SOURCE_DIR}/libcg APPEND
                 PROPERTY COMPILE_OPTIONS ${CG_FUZZ_FLAGS})
  endforeach()
endif()
foreach(src ${CG_FUZZ_TARGETS})
  get_filename_component(exe ${src} NAME_WE)
  string(REPLACE "fuzz_" "" name ${exe})
  if(CG_FUZZ)
    add_executable(${exe} ${src})
    target_compile_options(${exe} PRIVATE ${CG_FUZZ_FLAGS})
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    set(exe ${exe}_replay)
    add_executable(${exe} ${src} replay_main.cpp)
    add_test(NAME Fuzz.Replay.${name} COMMAND ${exe} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${exe} PRIVATE cg::cg)
  target_compile_options(${exe} PRIVATE ${CG_WARNINGS})
endforeach()
