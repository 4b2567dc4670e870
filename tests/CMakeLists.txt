# Unit tests mirror libcg modules: tests/unit/<module>/*.cpp -> one executable per module.
# Integration tests (tests/integration/*.cpp) run the tools as subprocesses.
include(GoogleTest)
# Paths are compiled in (the test binaries also run without ctest); tests/support sets the
# Open MPI variables that let mpirun run as root in CI containers.
add_library(cg_testing STATIC support/testing.cpp)
target_include_directories(cg_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cg_testing PUBLIC cg::cg LAMMPS::lammps GTest::gtest)  # the tests call LAMMPS directly too
target_compile_definitions(cg_testing PRIVATE
  CG_TEST_BIN_DIR="${PROJECT_BINARY_DIR}/bin" CG_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

file(GLOB CG_TEST_MODULES LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*)
foreach(dir ${CG_TEST_MODULES} ${CMAKE_CURRENT_SOURCE_DIR}/integration)
  file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cpp)
  if(srcs)
    get_filename_component(mod ${dir} NAME)
    set(exe test_${mod})
    add_executable(${exe} ${srcs})
    target_link_libraries(${exe} PRIVATE cg_testing GTest::gtest_main)
    target_compile_options(${exe} PRIVATE ${CG_WARNINGS})
    if(CG_TOOLS)
      add_dependencies(${exe} ${CG_TOOLS})
    endif()
    gtest_discover_tests(${exe} DISCOVERY_TIMEOUT 60 WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endif()
endforeach()

# cmake --install + find_package(cg) from another project.
# The consumer is built with this build's compiler and flags (a sanitizer build's libraries need
# the sanitizer's runtime at link time).
add_test(NAME Install.FindPackageAndLink
         COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DSRC=${PROJECT_SOURCE_DIR}
                 -DCXX=${CMAKE_CXX_COMPILER} "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}"
                 "-DLINK_FLAGS=${CMAKE_EXE_LINKER_FLAGS}" -P ${CMAKE_CURRENT_SOURCE_DIR}/install/check.cmake)

# House rules: no function of libcg/src over 80 lines without a stated reason (tools/lint).
add_test(NAME Lint.FunctionLengths
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/lint/function_lengths.py --check
                 ${PROJECT_SOURCE_DIR}/libcg/src)

# The layering: a wrong-way include does not compile (tests/layers/check.cmake).
get_target_property(_cg_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
add_test(NAME Layers.WrongWayIncludeFails
         COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DVIEWS=${PROJECT_BINARY_DIR}/libcg/views
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/layers -DEIGEN=${_cg_eigen_inc}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/layers/check.cmake)

# Fuzz targets: replayed over their corpus here (tests/fuzz/CMakeLists.txt).
add_subdirectory(fuzz)

# The Makefile workflows on reduced sizes (label "workflow": ctest -L workflow runs them alone,
# -LE workflow skips them). Each runs make -j2, so they run one at a time.
set(CG_WORKFLOW_CASES default chain1d fcc-lj cu-eam peri-projectile stress-fields stress-fields-indent)
foreach(case ${CG_WORKFLOW_CASES})
  add_test(NAME Workflow.${case}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/workflows/test_workflow.py ${case}
                   --bin ${PROJECT_BINARY_DIR}/bin --out ${PROJECT_BINARY_DIR}/workflow-tests/${case})
  set_tests_properties(Workflow.${case} PROPERTIES LABELS workflow RUN_SERIAL TRUE TIMEOUT 900)
endforeach()
