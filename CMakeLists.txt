cmake_minimum_required(VERSION 3.25)
project(facesculpt VERSION 0.1.0 LANGUAGES C CXX)
# The core is linked into the shared C library (libfacesculpt.so) as well as the programs.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# Optional parts. An option that is ON but whose dependency is missing does not fail the
# configure: what remains is built, and a warning says what was left out and why. The core,
# the CLI (on the cpu backend) and their tests need none of them.
option(FACESCULPT_WITH_CERES "Ceres peer solver (bench --backend ceres, agreement tests)" ON)
option(FACESCULPT_WITH_VULKAN "Vulkan compute backend (needs the Vulkan SDK and glslc)" ON)
option(FACESCULPT_WITH_STUDIO "facesculpt-studio (needs Vulkan, GLFW and Dear ImGui)" ON)
option(FACESCULPT_WITH_PYTHON "the Python module facesculpt (needs pybind11 and the Python 3 headers)" ON)
# Checking builds (tools/sanitize, tools/fuzz; docs/reliability.md): everything compiled with
# AddressSanitizer + UndefinedBehaviorSanitizer, and with clang the libFuzzer harnesses.
option(FACESCULPT_SANITIZE "build everything with -fsanitize=address,undefined" OFF)
option(FACESCULPT_FUZZ "libFuzzer harnesses in tests/fuzz (clang; implies FACESCULPT_SANITIZE)" OFF)
if(FACESCULPT_SANITIZE OR FACESCULPT_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FACESCULPT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "facesculpt: FACESCULPT_FUZZ needs clang (CXX=clang++), libFuzzer is part of it")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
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
  engine/mesh_folds.cc
  engine/obj_io.cc
  engine/target_io.cc
  engine/software_render.cc
  engine/corpus/makehuman_head.cc
  engine/corpus/fold_relaxation.cc
  engine/corpus/subject_draw.cc
  engine/corpus/bone_template.cc
  engine/corpus/skin_landmarks.cc
  engine/corpus/corpus_builder.cc
  engine/corpus/corpus_report.cc
  engine/corpus/closed_skin.cc
  engine/corpus/face_openings.cc
  engine/corpus/ict_face.cc
  engine/corpus/nonrigid_icp.cc
  engine/corpus/ict_correspondence.cc
  engine/rigid_align.cc
  engine/model/corpus_reader.cc
  engine/model/subdivision.cc
  engine/model/patch_layout.cc
  engine/model/pca.cc
  engine/model/deformation_transfer.cc
  engine/model/expression.cc
  engine/model/mirror.cc
  engine/model/anatomy_sites.cc
  engine/model/model_builder.cc
  engine/model/model_io.cc
  engine/model/character_rig.cc
  engine/model/character_reader.cc
  engine/corpus/makehuman_body.cc
  engine/solver/solver.cc
  engine/solver/alm_assembly.cc
  engine/solver/overlap_moments.cc
  engine/solver/bone_fit.cc
  engine/solver/alm_problem.cc
  engine/solver/gauss_newton.cc
  engine/bench/scenarios.cc
  engine/bench/gesture.cc
  engine/eval/evaluation.cc
  engine/eval/winding_number.cc
  engine/eval/under_skin.cc
  engine/eval/edit_sequences.cc
  engine/editor/edit_mode.cc
  engine/editor/view.cc
  engine/editor/region.cc
  engine/editor/edit_op.cc
  engine/editor/editor.cc
  engine/editor/session.cc
  engine/editor/face_export.cc
  engine/editor/character.cc
)
target_include_directories(facesculpt_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/engine> $<INSTALL_INTERFACE:include/facesculpt>)
target_link_libraries(facesculpt_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  ZLIB::ZLIB PNG::PNG Threads::Threads TinyGLTF::TinyGLTF)
target_compile_options(facesculpt_core PRIVATE -Wall -Wextra)
# PUBLIC, so that a project using the installed package gets C++20 without setting it.
target_compile_features(facesculpt_core PUBLIC cxx_std_20)
# Where the checkout's assets and data are, for the programs and tests built here (not for
# installed consumers).
add_library(facesculpt_source_paths INTERFACE)
target_compile_definitions(facesculpt_source_paths INTERFACE
  FACESCULPT_ASSETS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/assets"
  FACESCULPT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# Which optional parts this build has, as FACESCULPT_HAVE_X=0|1 for the CLI, the studio and the
# tests (set below, once each part's dependencies are known). Not installed: the installed
# package says what it has through its targets and components.
add_library(facesculpt_features INTERFACE)

# Ceres, the off-the-shelf peer for benchmarks and agreement tests, in its own library.
set(FACESCULPT_HAVE_CERES OFF)
if(NOT FACESCULPT_WITH_CERES)
  message(STATUS "facesculpt: built without Ceres because FACESCULPT_WITH_CERES is OFF (no bench --backend ceres*, no Ceres agreement tests)")
else()
  find_package(Ceres QUIET)
  if(Ceres_FOUND)
    set(FACESCULPT_HAVE_CERES ON)
  else()
    message(WARNING "facesculpt: built without Ceres because find_package(Ceres) found none (install libceres-dev, or pass -DFACESCULPT_WITH_CERES=OFF to silence this)")
  endif()
endif()
if(FACESCULPT_HAVE_CERES)
  add_library(facesculpt_ceres engine/solver/ceres/ceres_solver.cc)
  target_link_libraries(facesculpt_ceres PUBLIC facesculpt_core PRIVATE Ceres::ceres)
  target_compile_options(facesculpt_ceres PRIVATE -Wall -Wextra)
endif()

# The Vulkan layer and the compute backend.
set(FACESCULPT_HAVE_VULKAN OFF)
if(NOT FACESCULPT_WITH_VULKAN)
  message(STATUS "facesculpt: built without Vulkan because FACESCULPT_WITH_VULKAN is OFF (cpu backend only; no facesculpt_vulkan, embed_vulkan or studio)")
else()
  find_package(Vulkan QUIET OPTIONAL_COMPONENTS glslc)
  if(NOT Vulkan_FOUND)
    message(WARNING "facesculpt: built without Vulkan because find_package(Vulkan) found no headers and loader (install libvulkan-dev, or pass -DFACESCULPT_WITH_VULKAN=OFF to silence this)")
  elseif(NOT Vulkan_glslc_FOUND)
    message(WARNING "facesculpt: built without Vulkan because glslc, which compiles the compute kernels, was not found (install glslc, or pass -DFACESCULPT_WITH_VULKAN=OFF to silence this)")
  else()
    set(FACESCULPT_HAVE_VULKAN ON)
  endif()
endif()

# facesculpt_add_shaders(<var> <shader>...): compiles each GLSL shader to SPIR-V emitted as C
# array text, ${FACESCULPT_SHADER_DIR}/<file name>.inc, for a C++ source to #include inside an
# initializer; <var> gets the .inc paths, to list in that source's target. glslc writes a
# depfile of every file the shader #includes (compute/ is on the include path, for headers
# shared with C++), so editing one rebuilds exactly the shaders that use it.
set(FACESCULPT_SHADER_DIR ${CMAKE_CURRENT_BINARY_DIR}/shaders)
function(facesculpt_add_shaders out_var)
  set(incs)
  foreach(src IN LISTS ARGN)
    get_filename_component(src ${src} ABSOLUTE)
    get_filename_component(name ${src} NAME)
    set(out ${FACESCULPT_SHADER_DIR}/${name}.inc)
    add_custom_command(OUTPUT ${out}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${FACESCULPT_SHADER_DIR}
      COMMAND ${Vulkan_GLSLC_EXECUTABLE} --target-env=vulkan1.1 -O -mfmt=num
              -I ${PROJECT_SOURCE_DIR}/compute -MD -MF ${out}.d -o ${out} ${src}
      DEPENDS ${src}
      DEPFILE ${out}.d
      COMMENT "glslc ${name}" VERBATIM)
    list(APPEND incs ${out})
  endforeach()
  set(${out_var} ${incs} PARENT_SCOPE)
endfunction()

if(FACESCULPT_HAVE_VULKAN)
file(GLOB FACESCULPT_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compute/*.comp)
facesculpt_add_shaders(FACESCULPT_SHADER_INCS ${FACESCULPT_SHADERS})
add_library(facesculpt_vulkan
  engine/vulkan/vulkan_context.cc
  engine/vulkan/vulkan_dispatch.cc
  engine/vulkan/kernel_set.cc
  engine/vulkan/command_pool.cc
  engine/vulkan/transfer.cc
  compute/device_layout.cc
  compute/solve_inputs.cc
  compute/solver_kernels.cc
  compute/command_program.cc
  compute/vulkan_solver.cc
  compute/vulkan_solver_testing.cc
  ${FACESCULPT_SHADER_INCS}
)
target_include_directories(facesculpt_vulkan PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/compute> $<INSTALL_INTERFACE:include/facesculpt>
  PRIVATE ${FACESCULPT_SHADER_DIR})
target_link_libraries(facesculpt_vulkan PUBLIC facesculpt_core Vulkan::Vulkan)
# {VK_STRUCTURE_TYPE_...} initializers leave the other members zero on purpose.
target_compile_options(facesculpt_vulkan PRIVATE -Wall -Wextra -Wno-missing-field-initializers)
target_compile_features(facesculpt_vulkan PUBLIC cxx_std_20)
endif()

target_compile_definitions(facesculpt_features INTERFACE
  FACESCULPT_HAVE_CERES=$<BOOL:${FACESCULPT_HAVE_CERES}> FACESCULPT_HAVE_VULKAN=$<BOOL:${FACESCULPT_HAVE_VULKAN}>)

# Option parsing, sculpt-script ops and the choice of solver backend, shared by the CLI and
# the studio.
add_library(facesculpt_ui_common ui/cli/args.cc ui/common/solver_backend.cc)
target_include_directories(facesculpt_ui_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ui/common)
target_link_libraries(facesculpt_ui_common PUBLIC facesculpt_core facesculpt_features)
if(FACESCULPT_HAVE_VULKAN)
  target_link_libraries(facesculpt_ui_common PUBLIC facesculpt_vulkan)
endif()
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
target_link_libraries(facesculpt PRIVATE facesculpt_ui_common facesculpt_core facesculpt_features
  facesculpt_source_paths)
if(FACESCULPT_HAVE_CERES)
  target_link_libraries(facesculpt PRIVATE facesculpt_ceres)
endif()
if(FACESCULPT_HAVE_VULKAN)
  target_link_libraries(facesculpt PRIVATE facesculpt_vulkan)
endif()
target_compile_options(facesculpt PRIVATE -Wall -Wextra)

# The studio: Dear ImGui (Debian's static libimgui, with its Vulkan backend) over the renderer;
# its mesh shaders compiled like the compute kernels.
set(FACESCULPT_HAVE_STUDIO OFF)
if(NOT FACESCULPT_WITH_STUDIO)
  message(STATUS "facesculpt: built without the studio because FACESCULPT_WITH_STUDIO is OFF")
elseif(NOT FACESCULPT_HAVE_VULKAN)
  message(STATUS "facesculpt: built without the studio because it needs Vulkan, which this build does not have")
else()
  set(studio_missing)
  find_package(glfw3 3.3 QUIET)
  if(NOT glfw3_FOUND)
    list(APPEND studio_missing "GLFW 3.3 (libglfw3-dev)")
  endif()
  find_package(PkgConfig QUIET)
  if(PKG_CONFIG_FOUND)
    pkg_check_modules(IMGUI QUIET IMPORTED_TARGET imgui)
  endif()
  if(NOT IMGUI_FOUND)
    list(APPEND studio_missing "Dear ImGui's pkg-config module imgui (libimgui-dev)")
  else()
    # The platform and renderer backends' headers, wherever the distribution puts them.
    find_path(FACESCULPT_IMGUI_BACKENDS_DIR imgui_impl_vulkan.h HINTS ${IMGUI_INCLUDE_DIRS}
      PATH_SUFFIXES imgui/backends backends)
    if(NOT FACESCULPT_IMGUI_BACKENDS_DIR)
      list(APPEND studio_missing "Dear ImGui's backend header imgui_impl_vulkan.h")
    endif()
  endif()
  if(studio_missing)
    list(JOIN studio_missing ", " studio_missing)
    message(WARNING "facesculpt: built without the studio because it needs ${studio_missing}, not found (or pass -DFACESCULPT_WITH_STUDIO=OFF to silence this)")
  else()
    set(FACESCULPT_HAVE_STUDIO ON)
  endif()
endif()

if(FACESCULPT_HAVE_STUDIO)
facesculpt_add_shaders(FACESCULPT_STUDIO_SHADER_INCS ui/studio/mesh.vert ui/studio/mesh.frag)
# The studio's input controllers, without a window or a GPU, for its executable and its tests.
add_library(facesculpt_studio_ui STATIC ui/studio/camera.cc ui/studio/viewport.cc)
target_include_directories(facesculpt_studio_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ui/studio)
target_link_libraries(facesculpt_studio_ui PUBLIC facesculpt_core)
target_compile_options(facesculpt_studio_ui PRIVATE -Wall -Wextra)
add_executable(facesculpt-studio ui/studio/studio_main.cc ui/studio/app.cc ui/studio/panel.cc
  ui/studio/workspace.cc ui/studio/scene_meshes.cc ui/studio/renderer.cc ui/studio/swapchain.cc
  ${FACESCULPT_STUDIO_SHADER_INCS})
target_include_directories(facesculpt-studio PRIVATE ${FACESCULPT_SHADER_DIR} ${FACESCULPT_IMGUI_BACKENDS_DIR})
target_link_libraries(facesculpt-studio PRIVATE facesculpt_studio_ui facesculpt_ui_common facesculpt_vulkan facesculpt_core
  facesculpt_source_paths PkgConfig::IMGUI glfw Vulkan::Vulkan)
target_compile_options(facesculpt-studio PRIVATE -Wall -Wextra -Wno-missing-field-initializers)
endif()

if(FACESCULPT_HAVE_VULKAN)
  # A host application that owns the Vulkan device and embeds the solver (docs/embedding.md).
  add_executable(embed_vulkan ui/examples/embed_vulkan.cc)
  target_link_libraries(embed_vulkan PRIVATE facesculpt_vulkan facesculpt_core)
  target_compile_options(embed_vulkan PRIVATE -Wall -Wextra -Wno-missing-field-initializers)
endif()

# The C ABI (docs/embedding.md#c): libfacesculpt.so, versioned, exporting only fs_* (a version
# script). Its Vulkan code is the backend's sources compiled again against volk, loaded at run
# time through the host's vkGetInstanceProcAddr, so the library links no loader; without volk
# (Debian libvulkan-volk-dev) or Vulkan it is built with the cpu backend only.
set(FACESCULPT_C_SOURCES ui/capi/facesculpt_capi.cc)
set(FACESCULPT_C_VULKAN OFF)
if(FACESCULPT_HAVE_VULKAN)
  find_path(FACESCULPT_VOLK_DIR volk.h volk.c)
  if(FACESCULPT_VOLK_DIR AND EXISTS ${FACESCULPT_VOLK_DIR}/volk.c)
    set(FACESCULPT_C_VULKAN ON)
    list(APPEND FACESCULPT_C_SOURCES ${FACESCULPT_VOLK_DIR}/volk.c
      engine/vulkan/vulkan_context.cc engine/vulkan/vulkan_dispatch.cc engine/vulkan/kernel_set.cc engine/vulkan/command_pool.cc
      engine/vulkan/transfer.cc compute/device_layout.cc compute/solve_inputs.cc compute/solver_kernels.cc
      compute/command_program.cc compute/vulkan_solver.cc ${FACESCULPT_SHADER_INCS})
  else()
    message(WARNING "facesculpt: libfacesculpt.so built with the cpu backend only: volk (libvulkan-volk-dev) was not found")
  endif()
endif()
add_library(facesculpt_c SHARED ${FACESCULPT_C_SOURCES})
set_target_properties(facesculpt_c PROPERTIES OUTPUT_NAME facesculpt VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR} EXPORT_NAME c CXX_VISIBILITY_PRESET hidden C_VISIBILITY_PRESET hidden
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ui/capi/facesculpt.map)
target_include_directories(facesculpt_c PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/ui/capi>
  $<INSTALL_INTERFACE:include> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/engine ${CMAKE_CURRENT_SOURCE_DIR}/compute)
target_link_libraries(facesculpt_c PRIVATE facesculpt_core ${CMAKE_DL_LIBS})
target_link_options(facesculpt_c PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/ui/capi/facesculpt.map
  -Wl,--no-undefined)
target_compile_definitions(facesculpt_c PRIVATE FACESCULPT_HAVE_VULKAN=$<BOOL:${FACESCULPT_C_VULKAN}>)
if(FACESCULPT_C_VULKAN)
  target_compile_definitions(facesculpt_c PRIVATE FACESCULPT_VOLK VK_NO_PROTOTYPES)
  target_include_directories(facesculpt_c PRIVATE ${FACESCULPT_VOLK_DIR} ${FACESCULPT_SHADER_DIR} ${Vulkan_INCLUDE_DIRS})
endif()
target_compile_options(facesculpt_c PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wno-missing-field-initializers>)
target_sources(facesculpt_c PUBLIC FILE_SET c_header TYPE HEADERS BASE_DIRS ui/capi FILES ui/capi/facesculpt.h)

# The Python module `facesculpt` (docs/python.md): pybind11 bindings of the editor, both
# backends and the validation hooks (the CPU reference's terms, J, J^T J and gradient; the
# device's J^T J and gradient through the Vulkan test hooks, which it links), built into
# python/ of the build tree, where tests/python finds it. Not installed. It links the static
# libraries into a shared object, so they are compiled position-independent. Not in sanitizer
# builds: python3 cannot load an AddressSanitizer-instrumented module.
set(FACESCULPT_HAVE_PYTHON OFF)
if(NOT FACESCULPT_WITH_PYTHON)
  message(STATUS "facesculpt: built without the Python module because FACESCULPT_WITH_PYTHON is OFF")
elseif(FACESCULPT_SANITIZE OR FACESCULPT_FUZZ)
  message(STATUS "facesculpt: built without the Python module because this build is sanitized (python3 cannot load it)")
else()
  find_package(Python3 QUIET COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.6 CONFIG QUIET)
  endif()
  if(NOT Python3_FOUND)
    message(STATUS "facesculpt: built without the Python module because the Python 3 interpreter and headers were not found (install python3-dev, or pass -DFACESCULPT_WITH_PYTHON=OFF)")
  elseif(NOT pybind11_FOUND)
    message(STATUS "facesculpt: built without the Python module because pybind11 was not found (install pybind11-dev, or pass -DFACESCULPT_WITH_PYTHON=OFF)")
  else()
    set(FACESCULPT_HAVE_PYTHON ON)
  endif()
endif()
if(FACESCULPT_HAVE_PYTHON)
  set_target_properties(facesculpt_core facesculpt_ui_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
  pybind11_add_module(facesculpt_python MODULE NO_EXTRAS ui/python/facesculpt_module.cc ui/python/validation.cc)
  set_target_properties(facesculpt_python PROPERTIES OUTPUT_NAME facesculpt
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  target_link_libraries(facesculpt_python PRIVATE facesculpt_ui_common facesculpt_core facesculpt_features)
  if(FACESCULPT_HAVE_VULKAN)
    set_target_properties(facesculpt_vulkan PROPERTIES POSITION_INDEPENDENT_CODE ON)
    target_link_libraries(facesculpt_python PRIVATE facesculpt_vulkan)
  endif()
  target_compile_definitions(facesculpt_python PRIVATE FACESCULPT_VERSION="${PROJECT_VERSION}")
  target_compile_options(facesculpt_python PRIVATE -Wall -Wextra)
endif()

# The library as a CMake package: find_package(facesculpt) gives facesculpt::facesculpt (the
# core, and the Vulkan backend when this build has it: component "vulkan"), public headers
# under include/facesculpt. Each installed library installs its own headers and no others, so
# nothing installed names a header or a dependency that is not installed: the core has
# engine/ less the Ceres peer and the Vulkan layer; the Vulkan backend engine/vulkan/ and
# compute/ (installed at the top, where vulkan_solver.h always was).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
file(GLOB_RECURSE FACESCULPT_CORE_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/engine/*.h)
list(FILTER FACESCULPT_CORE_HEADERS EXCLUDE REGEX "/engine/(solver/ceres|vulkan)/")
target_sources(facesculpt_core PUBLIC FILE_SET HEADERS BASE_DIRS engine FILES ${FACESCULPT_CORE_HEADERS})
set(FACESCULPT_INSTALLED_TARGETS facesculpt_core)
add_library(facesculpt_library INTERFACE)
set_target_properties(facesculpt_library PROPERTIES EXPORT_NAME facesculpt)
target_link_libraries(facesculpt_library INTERFACE facesculpt_core)
target_compile_features(facesculpt_library INTERFACE cxx_std_20)
if(FACESCULPT_HAVE_VULKAN)
  # The public Vulkan API: the context layer and the solver's facade. The solver's internals
  # (device layout, kernels, command program, test hooks) stay in the build tree.
  file(GLOB FACESCULPT_VULKAN_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/engine/vulkan/*.h)
  list(APPEND FACESCULPT_VULKAN_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/compute/vulkan_solver.h)
  target_sources(facesculpt_vulkan PUBLIC FILE_SET HEADERS BASE_DIRS engine compute FILES ${FACESCULPT_VULKAN_HEADERS})
  target_link_libraries(facesculpt_library INTERFACE facesculpt_vulkan)
  list(APPEND FACESCULPT_INSTALLED_TARGETS facesculpt_vulkan)
endif()
install(TARGETS ${FACESCULPT_INSTALLED_TARGETS} facesculpt_library EXPORT facesculptTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  FILE_SET HEADERS DESTINATION include/facesculpt)
install(TARGETS facesculpt_c EXPORT facesculptTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  FILE_SET c_header DESTINATION include)
install(EXPORT facesculptTargets NAMESPACE facesculpt:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facesculpt)
configure_package_config_file(tools/facesculptConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/facesculptConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facesculpt)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/facesculptConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/facesculptConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/facesculptConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facesculpt)

if(FACESCULPT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
