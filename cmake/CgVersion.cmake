# CG_VERSION: `git describe` of the source tree at configure time, else the project version.
find_package(Git QUIET)
set(CG_VERSION "${PROJECT_VERSION}")
if(GIT_FOUND AND EXISTS "${PROJECT_SOURCE_DIR}/.git")
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --tags
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE _cg_git
    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE _cg_rc)
  if(_cg_rc EQUAL 0 AND _cg_git)
    set(CG_VERSION "${PROJECT_VERSION}+git.${_cg_git}")
  endif()
endif()
message(STATUS "cg version: ${CG_VERSION}")
