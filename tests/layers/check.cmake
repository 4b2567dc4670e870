# The layering is enforced by the include views (libcg/CMakeLists.txt): compiled with density's
# view, an include of its own header compiles and an include of pd's (a higher layer) does not.
# Arguments: -DCXX=<compiler> -DVIEWS=<build>/libcg/views -DOUT=<scratch dir> -DEIGEN=<include dir>
file(MAKE_DIRECTORY ${OUT})
file(WRITE ${OUT}/own.cpp "#include \"cg/density/kernel.hpp\"\nint main() { return 0; }\n")
file(WRITE ${OUT}/wrong.cpp "#include \"cg/pd/model.hpp\"\nint main() { return 0; }\n")
foreach(src own wrong)
  execute_process(COMMAND ${CXX} -std=c++20 -fsyntax-only -I${VIEWS}/density -isystem ${EIGEN} ${OUT}/${src}.cpp
                  RESULT_VARIABLE rc_${src} OUTPUT_VARIABLE out_${src} ERROR_VARIABLE err_${src})
endforeach()
if(NOT rc_own EQUAL 0)
  message(FATAL_ERROR "density's own header does not compile with its view:\n${err_own}")
endif()
if(rc_wrong EQUAL 0)
  message(FATAL_ERROR "density's view lets a pd header in: the layering is not enforced")
endif()
string(FIND "${err_wrong}" "cg/pd/model.hpp" at)
if(at EQUAL -1)
  message(FATAL_ERROR "the wrong-way include failed for another reason:\n${err_wrong}")
endif()
message(STATUS "layers: own include compiles, wrong-way include fails")
