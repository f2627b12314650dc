cmake_minimum_required(VERSION 3.25)
project(facesculpt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)

# Core library: corpus, geometry and I/O. Later issues add model, solver and Vulkan modules.
add_library(facesculpt_core
  engine/atomic_output.cc
  engine/bvh.cc
  engine/mesh.cc
  engine/obj_io.cc
  engine/target_io.cc
  engine/software_render.cc
  engine/corpus/makehuman_head.cc
  engine/corpus/subject_draw.cc
  engine/corpus/bone_template.cc
  engine/corpus/skin_landmarks.cc
  engine/corpus/corpus_builder.cc
  engine/corpus/corpus_report.cc
  engine/corpus/closed_skin.cc
  engine/rigid_align.cc
  engine/model/corpus_reader.cc
  engine/model/subdivision.cc
  engine/model/patch_layout.cc
  engine/model/pca.cc
  engine/model/model_builder.cc
  engine/model/model_io.cc
  engine/solver/solver.cc
  engine/solver/alm_problem.cc
  engine/solver/gauss_newton.cc
  engine/solver/scenarios.cc
  engine/eval/evaluation.cc
  engine/editor/editor.cc
  engine/editor/face_export.cc
)
target_include_directories(facesculpt_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/engine> $<INSTALL_INTERFACE:include/facesculpt>)
target_link_libraries(facesculpt_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  ZLIB::ZLIB PNG::PNG Threads::Threads TinyGLTF::TinyGLTF)
target_compile_options(facesculpt_core PRIVATE -Wall -Wextra)
# Where the checkout's assets and data are, for the programs and tests built here (not for
# installed consumers).
add_library(facesculpt_source_paths INTERFACE)
target_compile_definitions(facesculpt_source_paths INTERFACE
  FACESCULPT_ASSETS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/assets"
  FACESCULPT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# Ceres, the off-the-shelf peer for benchmarks and agreement tests, in its own library.
find_package(Ceres REQUIRED)
add_library(facesculpt_ceres engine/solver/ceres/ceres_solver.cc)
target_link_libraries(facesculpt_ceres PUBLIC facesculpt_core PRIVATE Ceres::ceres)
target_compile_options(facesculpt_ceres PRIVATE -Wall -Wextra)

# The Vulkan layer and the compute backend. Shaders are compiled at build time to SPIR-V,
# emitted as C array text (glslc -mfmt=num) that compute/vulkan_solver.cc includes.
find_package(Vulkan REQUIRED COMPONENTS glslc)
file(GLOB FACESCULPT_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compute/*.comp)
set(FACESCULPT_SHADER_DIR ${CMAKE_CURRENT_BINARY_DIR}/shaders)
set(FACESCULPT_SHADER_INCS)
foreach(src ${FACESCULPT_SHADERS})
  get_filename_component(name ${src} NAME)
  set(out ${FACESCULPT_SHADER_DIR}/${name}.inc)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${FACESCULPT_SHADER_DIR}
    COMMAND ${Vulkan_GLSLC_EXECUTABLE} --target-env=vulkan1.1 -O -mfmt=num -o ${out} ${src}
    DEPENDS ${src} ${CMAKE_CURRENT_SOURCE_DIR}/compute/common.glsl
    COMMENT "glslc ${name}" VERBATIM)
  list(APPEND FACESCULPT_SHADER_INCS ${out})
endforeach()
add_library(facesculpt_vulkan
  engine/vulkan/vulkan_context.cc
  engine/vulkan/kernel_set.cc
  compute/vulkan_solver.cc
  ${FACESCULPT_SHADER_INCS}
)
target_include_directories(facesculpt_vulkan PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/compute> $<INSTALL_INTERFACE:include/facesculpt>
  PRIVATE ${FACESCULPT_SHADER_DIR})
target_link_libraries(facesculpt_vulkan PUBLIC facesculpt_core Vulkan::Vulkan)
# {VK_STRUCTURE_TYPE_...} initializers leave the other members zero on purpose.
target_compile_options(facesculpt_vulkan PRIVATE -Wall -Wextra -Wno-missing-field-initializers)

# Option parsing and sculpt-script ops, shared by the CLI and the studio.
add_library(facesculpt_ui_common ui/cli/args.cc ui/cli/script_ops.cc)
target_link_libraries(facesculpt_ui_common PUBLIC facesculpt_core)
target_compile_options(facesculpt_ui_common PRIVATE -Wall -Wextra)

add_executable(facesculpt
  ui/cli/main.cc
  ui/cli/cmd_corpus.cc
  ui/cli/cmd_render.cc
  ui/cli/cmd_build.cc
  ui/cli/cmd_info.cc
  ui/cli/cmd_bench.cc
  ui/cli/cmd_eval.cc
  ui/cli/cmd_sculpt.cc
)
target_link_libraries(facesculpt PRIVATE facesculpt_ui_common facesculpt_core facesculpt_ceres facesculpt_vulkan
  facesculpt_source_paths)
target_compile_options(facesculpt PRIVATE -Wall -Wextra)

# The studio: Dear ImGui (Debian's static libimgui, with its Vulkan backend) over the renderer;
# its mesh shaders compiled like the compute kernels.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
set(FACESCULPT_STUDIO_SHADER_INCS)
foreach(src ${CMAKE_CURRENT_SOURCE_DIR}/ui/studio/mesh.vert ${CMAKE_CURRENT_SOURCE_DIR}/ui/studio/mesh.frag)
  get_filename_component(name ${src} NAME)
  set(out ${FACESCULPT_SHADER_DIR}/${name}.inc)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${FACESCULPT_SHADER_DIR}
    COMMAND ${Vulkan_GLSLC_EXECUTABLE} --target-env=vulkan1.1 -O -mfmt=num -o ${out} ${src}
    DEPENDS ${src} COMMENT "glslc ${name}" VERBATIM)
  list(APPEND FACESCULPT_STUDIO_SHADER_INCS ${out})
endforeach()
find_package(glfw3 3.3 REQUIRED)
add_executable(facesculpt-studio ui/studio/studio_main.cc ui/studio/renderer.cc ui/studio/swapchain.cc
  ${FACESCULPT_STUDIO_SHADER_INCS})
target_include_directories(facesculpt-studio PRIVATE ${FACESCULPT_SHADER_DIR} /usr/include/imgui/backends)
target_link_libraries(facesculpt-studio PRIVATE facesculpt_ui_common facesculpt_vulkan facesculpt_core
  facesculpt_source_paths PkgConfig::IMGUI glfw Vulkan::Vulkan)
target_compile_options(facesculpt-studio PRIVATE -Wall -Wextra -Wno-missing-field-initializers)

# A host application that owns the Vulkan device and embeds the solver (docs/embedding.md).
add_executable(embed_vulkan ui/examples/embed_vulkan.cc)
target_link_libraries(embed_vulkan PRIVATE facesculpt_vulkan facesculpt_core)
target_compile_options(embed_vulkan PRIVATE -Wall -Wextra -Wno-missing-field-initializers)

# The library as a CMake package: find_package(facesculpt) gives facesculpt::facesculpt (the
# core and the Vulkan backend), public headers under include/facesculpt.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
add_library(facesculpt_library INTERFACE)
set_target_properties(facesculpt_library PROPERTIES EXPORT_NAME facesculpt)
target_link_libraries(facesculpt_library INTERFACE facesculpt_core facesculpt_vulkan)
install(TARGETS facesculpt_core facesculpt_vulkan facesculpt_library EXPORT facesculptTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY engine/ DESTINATION include/facesculpt FILES_MATCHING PATTERN "*.h")
install(FILES compute/vulkan_solver.h DESTINATION include/facesculpt)
install(EXPORT facesculptTargets NAMESPACE facesculpt:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facesculpt)
configure_package_config_file(tools/facesculptConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/facesculptConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facesculpt)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/facesculptConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/facesculptConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/facesculptConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facesculpt)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
