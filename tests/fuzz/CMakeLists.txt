# Fuzz targets (one LLVMFuzzerTestOneInput per fuzz_<name>.cpp) for the readers of files other
# programs write. With CG_FUZZ (clang; preset "fuzz", scripts in tests/fuzz/run.sh) each is a
# libFuzzer binary fuzz_<name> with address and undefined-behaviour sanitizers; in every other
# build it is a replay binary run by the suite over tests/fuzz/corpus/<name> (seconds).
file(GLOB CG_FUZZ_TARGETS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${CG_FUZZ_TARGETS})
  get_filename_component(exe ${src} NAME_WE)
  string(REPLACE "fuzz_" "" name ${exe})
  if(CG_FUZZ)
    add_executable(${exe} ${src})
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe ${exe}_replay)
    add_executable(${exe} ${src} replay_main.cpp)
    add_test(NAME Fuzz.Replay.${name} COMMAND ${exe} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${exe} PRIVATE cg::cg)
  target_compile_options(${exe} PRIVATE ${CG_WARNINGS})
endforeach()
