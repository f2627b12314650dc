# A host written in C (compiled as C) that uses the installed libfacesculpt.so through its C
# ABI only (tests/CMakeLists.txt builds and runs it). With EXPECT_VULKAN it also creates its own
# Vulkan device and hands it over.
cmake_minimum_required(VERSION 3.25)
project(facesculpt_c_consumer LANGUAGES C)
find_package(facesculpt 0.1 REQUIRED)
add_executable(consumer consumer.c)
set_target_properties(consumer PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(consumer PRIVATE -Wall -Wextra -Werror -pedantic -Wno-missing-field-initializers)
target_link_libraries(consumer PRIVATE facesculpt::c m)
if(EXPECT_VULKAN)
  find_package(Vulkan REQUIRED)
  target_link_libraries(consumer PRIVATE Vulkan::Vulkan)
  target_compile_definitions(consumer PRIVATE CONSUMER_VULKAN=1)
endif()
