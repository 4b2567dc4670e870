# Benchmark programs (not tests: they assert nothing and print timings). Built only when asked,
# e.g. `cmake --build build/release --target bench_body`; the scripts beside them do that.
add_executable(bench_body EXCLUDE_FROM_ALL body/bench_body.cpp)
target_link_libraries(bench_body PRIVATE cg::cg)
target_compile_options(bench_body PRIVATE ${CG_WARNINGS})
add_executable(stamp_rate EXCLUDE_FROM_ALL density/stamp_rate.cpp)
target_link_libraries(stamp_rate PRIVATE cg::cg)
