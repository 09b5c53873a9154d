find_package(GTest REQUIRED)
include(GoogleTest)

set(FACET_TEST_OUTPUT_DIR ${CMAKE_BINARY_DIR}/test-output)
file(MAKE_DIRECTORY ${FACET_TEST_OUTPUT_DIR})

function(facet_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE facet_jobs GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    FACET_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    FACET_TEST_OUTPUT_DIR="${FACET_TEST_OUTPUT_DIR}"
    FACET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    FACET_EXE="$<TARGET_FILE:facet>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${name}" FIXTURES_SETUP glb_outputs)
endfunction()

# The I/O and mesh suites also run under ASan+UBSan (scripts/test builds build-asan).
facet_test(mesh_tests core/mesh/halfedge_mesh_test.cpp core/mesh/mesh_ops_test.cpp)
facet_test(io_tests core/io/readers_test.cpp core/io/writers_test.cpp core/io/bad_input_test.cpp)
facet_test(analysis_tests core/analysis/analyze_test.cpp)
facet_test(remesh_tests core/remesh/decimate_test.cpp core/remesh/subdivide_test.cpp)
facet_test(curves_tests core/curves/curves_test.cpp)
facet_test(implicit_tests core/implicit/implicit_test.cpp)
facet_test(levelset_tests core/levelset/level_set_test.cpp)
facet_test(fluid_tests core/fluid/fluid_test.cpp)
if(NOT FACET_SANITIZE)
  facet_test(cli_tests server/cli_test.cpp server/schema_test.cpp)
  add_dependencies(cli_tests facet)
endif()
# The API through real HTTP (also under ASan+UBSan: the server parses untrusted requests).
facet_test(api_tests api/api_test.cpp)
target_link_libraries(api_tests PRIVATE facet_server)
add_dependencies(api_tests facet)

# Every GLB the suites wrote must pass the Khronos glTF-Validator (npm gltf-validator).
find_program(NODE node)
if(NODE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node/node_modules/gltf-validator)
  add_test(NAME gltf_validator
           COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/node/validate.mjs ${FACET_TEST_OUTPUT_DIR})
  set_tests_properties(gltf_validator PROPERTIES FIXTURES_REQUIRED glb_outputs)
elseif(NOT FACET_SANITIZE)
  message(WARNING "gltf-validator not installed (tests/node): run scripts/install-deps")
endif()

# Real responses of every route validated against proto/openapi.json (ajv), in node.
if(NODE AND NOT FACET_SANITIZE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node/node_modules/ajv)
  add_test(NAME openapi_contract COMMAND ${NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/node/openapi.test.mjs)
  set_tests_properties(openapi_contract PROPERTIES ENVIRONMENT "FACET_EXE=$<TARGET_FILE:facet>" TIMEOUT 120)
endif()

# The web page in Debian's chromium (playwright-core) against a real `facet serve`. Alone
# (RUN_SERIAL): it times a cancel and renders with SwiftShader on the CPU.
if(NODE AND NOT FACET_SANITIZE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node/node_modules/playwright-core)
  add_test(NAME page_tests COMMAND ${NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/node/page.test.mjs)
  set_tests_properties(page_tests PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE
    ENVIRONMENT "FACET_EXE=$<TARGET_FILE:facet>;FACET_TEST_OUTPUT_DIR=${FACET_TEST_OUTPUT_DIR}")
elseif(NOT FACET_SANITIZE)
  message(WARNING "playwright-core not installed (tests/node): run scripts/install-deps")
endif()
