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
facet_test(mesh_tests core/mesh/halfedge_mesh_test.cpp core/mesh/mesh_ops_test.cpp core/mesh/big_vector_test.cpp)
facet_test(io_tests core/io/readers_test.cpp core/io/writers_test.cpp core/io/bad_input_test.cpp)
target_link_libraries(io_tests PRIVATE PkgConfig::STB)  # stb_image decodes the PNG written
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

# scripts/bench puts its tables into bench/RESULTS.md between markers and keeps the notes around them.
if(NODE AND NOT FACET_SANITIZE)
  add_test(NAME bench_results_splice COMMAND ${NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/node/splice_results.test.mjs)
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

# The PostgreSQL store: a throwaway server (scripts/pg-test-cluster: initdb in the build
# folder, run as the unprivileged user postgres when root) for the API suite run again on
# PostgreSQL and for the cluster suite (replicas behind Debian's nginx).
find_program(PG_INITDB initdb PATHS /usr/lib/postgresql/15/bin /usr/lib/postgresql/16/bin NO_DEFAULT_PATH)
if(PG_INITDB)
  set(FACET_PG_DIR ${CMAKE_BINARY_DIR}/pg-test)
  # Fixed ports below the ephemeral range (32768-60999), where a client socket could hold them.
  if(FACET_SANITIZE)
    set(FACET_PG_PORT 25433)
  else()
    set(FACET_PG_PORT 25432)
  endif()
  set(FACET_PG_URL "host=127.0.0.1 port=${FACET_PG_PORT} user=facet dbname=postgres")
  add_test(NAME postgres_start COMMAND ${PROJECT_SOURCE_DIR}/scripts/pg-test-cluster start ${FACET_PG_DIR} ${FACET_PG_PORT})
  add_test(NAME postgres_stop COMMAND ${PROJECT_SOURCE_DIR}/scripts/pg-test-cluster stop ${FACET_PG_DIR})
  set_tests_properties(postgres_start PROPERTIES FIXTURES_SETUP postgres LABELS postgres TIMEOUT 120)
  set_tests_properties(postgres_stop PROPERTIES FIXTURES_CLEANUP postgres LABELS postgres TIMEOUT 120)
  # Under the sanitizers, without the suites that time a 1.3 M triangle job (as scripts/test).
  set(api_filter "*")
  if(FACET_SANITIZE)
    set(api_filter "-Api.CancelQueuedAndRunningJobs:Api.SurvivesSigkillMidJob:Api.SigtermRequeuesRunningJobs:Api.RunTimeLimitFailsTheJob:Api.SeveralListenersFollowOneJob")
  endif()
  add_test(NAME api_tests_postgres COMMAND api_tests --gtest_filter=${api_filter})
  set_tests_properties(api_tests_postgres PROPERTIES FIXTURES_REQUIRED postgres FIXTURES_SETUP glb_outputs LABELS postgres TIMEOUT 1200
    ENVIRONMENT "FACET_TEST_DATABASE_URL=${FACET_PG_URL}")
  find_program(NGINX nginx PATHS /usr/sbin)
  if(NGINX AND NOT FACET_SANITIZE)
    # One process: it starts a PostgreSQL of its own (it restarts it mid-run), replicas and nginx.
    add_executable(cluster_tests cluster/cluster_test.cpp)
    target_link_libraries(cluster_tests PRIVATE facet_server GTest::gtest_main)
    add_dependencies(cluster_tests facet)
    target_compile_definitions(cluster_tests PRIVATE
      FACET_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
      FACET_TEST_OUTPUT_DIR="${FACET_TEST_OUTPUT_DIR}"
      FACET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      FACET_EXE="$<TARGET_FILE:facet>"
      FACET_NGINX="${NGINX}"
      FACET_CLUSTER_DIR="${CMAKE_BINARY_DIR}/cluster-test")
    add_test(NAME cluster_tests COMMAND cluster_tests)
    set_tests_properties(cluster_tests PROPERTIES LABELS cluster TIMEOUT 900)
  elseif(NOT FACET_SANITIZE)
    message(WARNING "nginx not installed: no cluster tests (run scripts/install-deps)")
  endif()
elseif(NOT FACET_SANITIZE)
  message(WARNING "PostgreSQL server not installed: no PostgreSQL tests (run scripts/install-deps)")
endif()
