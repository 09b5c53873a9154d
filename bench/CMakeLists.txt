# Benchmarks against peer libraries (installed by scripts/bench, not by CI):
# tinyobjloader, meshoptimizer; the draco_encoder CLI and wrk are driven by scripts/bench.
find_path(TINYOBJ_INCLUDE tiny_obj_loader.h)
find_library(TINYOBJ_LIB tinyobjloader)
if(NOT TINYOBJ_INCLUDE OR NOT TINYOBJ_LIB)
  message(FATAL_ERROR "bench needs libtinyobjloader-dev (scripts/bench installs it)")
endif()
find_package(meshoptimizer REQUIRED)
add_executable(facet_bench facet_bench.cpp)
target_include_directories(facet_bench PRIVATE ${TINYOBJ_INCLUDE} ${PROJECT_SOURCE_DIR})
target_link_libraries(facet_bench PRIVATE facet_jobs ${TINYOBJ_LIB} meshoptimizer::meshoptimizer)
target_compile_definitions(facet_bench PRIVATE FACET_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data" FACET_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}")
