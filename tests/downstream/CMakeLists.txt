# A project outside lpesim that uses it as an installed package (scripts/ci_downstream.sh):
#   cmake -S tests/downstream -B <dir> -DCMAKE_PREFIX_PATH=<lpesim's install prefix>
cmake_minimum_required(VERSION 3.22)
project(lpesim_downstream LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(lpesim 0.1 REQUIRED)
add_executable(downstream main.cpp)
target_link_libraries(downstream PRIVATE lpesim::lpesim)
