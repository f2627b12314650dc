# A tiny project that uses the installed facesculpt package (tests/CMakeLists.txt builds it).
cmake_minimum_required(VERSION 3.25)
project(facesculpt_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(facesculpt 0.1 REQUIRED)
add_executable(consumer consumer.cc)
target_link_libraries(consumer PRIVATE facesculpt::facesculpt)
