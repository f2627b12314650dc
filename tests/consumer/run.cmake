# cmake -DBUILD_DIR= -DSOURCE_DIR= -DWORK_DIR= -DMODEL= [-DEXPECT_VULKAN=ON|OFF] [-DSCRATCH=ON] -P run.cmake
# Installs the build into a scratch prefix, builds the consumer project SOURCE_DIR (the C++ one
# here, or tests/c_consumer) against it and runs `consumer MODEL`; with SCRATCH, the consumer
# also gets a directory for its outputs, WORK_DIR/out.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "install failed: ${rc}")
endif()
# Headers of libraries that are not installed must not be either.
file(GLOB_RECURSE stray RELATIVE ${WORK_DIR}/prefix ${WORK_DIR}/prefix/include/facesculpt/solver/ceres/*)
if(NOT EXPECT_VULKAN)
  file(GLOB_RECURSE stray_vulkan RELATIVE ${WORK_DIR}/prefix ${WORK_DIR}/prefix/include/facesculpt/vulkan/*
       ${WORK_DIR}/prefix/include/facesculpt/vulkan_solver.h)
  list(APPEND stray ${stray_vulkan})
endif()
if(stray)
  message(FATAL_ERROR "installed headers of libraries that are not installed: ${stray}")
endif()
file(GLOB sonames ${WORK_DIR}/prefix/lib*/libfacesculpt.so.0)
if(NOT sonames)
  message(FATAL_ERROR "no libfacesculpt.so.0 installed")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build -DCMAKE_BUILD_TYPE=Release
                        -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DEXPECT_VULKAN=${EXPECT_VULKAN}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc)
  message(FATAL_ERROR "configuring the consumer failed:\n${out}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build --parallel 2
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc)
  message(FATAL_ERROR "building the consumer failed:\n${out}")
endif()
set(run_args ${MODEL})
if(SCRATCH)
  file(MAKE_DIRECTORY ${WORK_DIR}/out)
  list(APPEND run_args ${WORK_DIR}/out)
endif()
execute_process(COMMAND ${WORK_DIR}/build/consumer ${run_args} RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "the consumer failed: ${rc}")
endif()
