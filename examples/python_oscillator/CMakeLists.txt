# oscillator.py: the oscillator node in Python (docs/protocol.md §15), a node written without the
# C++ SDK. The build only generates its Python bindings, into ${CMAKE_BINARY_DIR}/gen-python: the
# wire protocol's (quicksand/wire/v1/messages_pb2.py) and its own settings schema's
# (py_oscillator_pb2.py). QS_PYTHON_NODE says whether it can run here; tests/ reads it.
#
# The interpreter is the one of oscillator.py's #! line, Debian's /usr/bin/python3, since that is
# what runs it when the coordinator launches it (another python3 on PATH may lack the modules).
set(QS_PYTHON3 /usr/bin/python3 CACHE FILEPATH "the Python that runs examples/python_oscillator/oscillator.py (its #! line)")
set(_qs_python_node OFF)
set(_qs_python_why "${QS_PYTHON3} not found")
if(EXISTS ${QS_PYTHON3})
  # The bindings protoc writes need the runtime's builder module (python3-protobuf >= 3.20).
  execute_process(
    COMMAND ${QS_PYTHON3} -c "import zmq, google.protobuf; from google.protobuf.internal import builder"
    RESULT_VARIABLE _qs_python_rc
    OUTPUT_QUIET ERROR_VARIABLE _qs_python_err ERROR_STRIP_TRAILING_WHITESPACE)
  if(_qs_python_rc EQUAL 0)
    set(_qs_python_node ON)
  else()
    string(REGEX REPLACE ".*\n" "" _qs_python_why "${_qs_python_err}")
  endif()
endif()
set(QS_PYTHON_NODE ${_qs_python_node} CACHE INTERNAL "the Python oscillator node can run (python3-zmq, python3-protobuf)")

if(NOT QS_PYTHON_NODE)
  message(STATUS "Python oscillator node: OFF (${_qs_python_why}); python_node_test will skip. "
                 "Install Debian's python3 python3-zmq python3-protobuf (tools/deps.sh does) and re-run cmake.")
  return()
endif()
message(STATUS "Python oscillator node: ON (${QS_PYTHON3})")

set(QS_PYTHON_GEN ${CMAKE_BINARY_DIR}/gen-python)
set(_qs_wire_proto ${CMAKE_SOURCE_DIR}/proto/quicksand/wire/v1/messages.proto)
set(_qs_py_proto ${CMAKE_CURRENT_SOURCE_DIR}/py_oscillator.proto)
add_custom_command(
  OUTPUT ${QS_PYTHON_GEN}/quicksand/wire/v1/messages_pb2.py ${QS_PYTHON_GEN}/py_oscillator_pb2.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${QS_PYTHON_GEN}
  COMMAND protobuf::protoc --python_out=${QS_PYTHON_GEN} -I ${CMAKE_SOURCE_DIR}/proto ${_qs_wire_proto}
  COMMAND protobuf::protoc --python_out=${QS_PYTHON_GEN} -I ${CMAKE_CURRENT_SOURCE_DIR} ${_qs_py_proto}
  DEPENDS ${_qs_wire_proto} ${_qs_py_proto} protobuf::protoc
  COMMENT "protoc --python_out: the Python oscillator node's bindings"
  VERBATIM)
add_custom_target(qs_python_bindings ALL
  DEPENDS ${QS_PYTHON_GEN}/quicksand/wire/v1/messages_pb2.py ${QS_PYTHON_GEN}/py_oscillator_pb2.py)
