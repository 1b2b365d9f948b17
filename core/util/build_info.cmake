# Writes the provenance source (build_info.cpp) from its template with the source revision
# of this moment: run by CMake in script mode on every build (core/CMakeLists.txt), so that
# a commit after configuring is recorded. configure_file leaves the file untouched when its
# text is unchanged, so an unchanged revision recompiles nothing.
#   cmake -DTEMPLATE=... -DOUTPUT=... -DSOURCE_DIR=... -DGIT_EXECUTABLE=... -DPROJECT_VERSION=...
#         -DCMAKE_CXX_COMPILER_ID=... -DCMAKE_CXX_COMPILER_VERSION=... -DPILEFLOW_BUILD_FLAGS=...
#         -DCMAKE_BUILD_TYPE=... -P build_info.cmake
set(PILEFLOW_REVISION "unknown")
if(GIT_EXECUTABLE)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --abbrev=12
                  WORKING_DIRECTORY ${SOURCE_DIR} OUTPUT_VARIABLE pileflow_git_revision
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE pileflow_git_result)
  if(pileflow_git_result EQUAL 0 AND pileflow_git_revision)
    set(PILEFLOW_REVISION "${pileflow_git_revision}")
  endif()
endif()
configure_file(${TEMPLATE} ${OUTPUT} @ONLY)
