# cmake -DBUILD_DIR= -DSOURCE_DIR= -DWORK_DIR= -DMODEL= [-DEXPECT_VULKAN=ON|OFF] -P run.cmake
# Installs the build into a scratch prefix, builds the C consumer against it, runs it.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "install failed: ${rc}")
endif()
file(GLOB sonames ${WORK_DIR}/prefix/lib*/libfacesculpt.so.0)
if(NOT sonames)
  message(FATAL_ERROR "no libfacesculpt.so.0 installed")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build -DCMAKE_BUILD_TYPE=Release
                        -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DEXPECT_VULKAN=${EXPECT_VULKAN}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc)
  message(FATAL_ERROR "configuring the C consumer failed:\n${out}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build --parallel 2
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc)
  message(FATAL_ERROR "building the C consumer failed:\n${out}")
endif()
file(MAKE_DIRECTORY ${WORK_DIR}/out)
execute_process(COMMAND ${WORK_DIR}/build/consumer ${MODEL} ${WORK_DIR}/out RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "the C consumer failed: ${rc}")
endif()
