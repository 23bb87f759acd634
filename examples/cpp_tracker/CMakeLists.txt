# The C++ tracker example, built against the installed walkgen-client package:
#   cmake -S client -B build/client && cmake --build build/client
#   cmake --install build/client --prefix /tmp/walkgen
#   cmake -S examples/cpp_tracker -B build/tracker -DCMAKE_PREFIX_PATH=/tmp/walkgen
#   cmake --build build/tracker
# SPDX-License-Identifier: MIT OR Apache-2.0
cmake_minimum_required(VERSION 3.16)
project(cpp_tracker LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(walkgen-client 0.1 REQUIRED)
add_executable(cpp_tracker main.cpp)
target_link_libraries(cpp_tracker PRIVATE walkgen-client::walkgen-client)
target_compile_options(cpp_tracker PRIVATE -Wall -Wextra -Werror)
