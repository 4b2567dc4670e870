# A separate project using the installed library: find_package(cg) and link cg::cg.
cmake_minimum_required(VERSION 3.25)
project(cg_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(cg REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE cg::cg)
