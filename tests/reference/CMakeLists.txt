# Generators of reference outputs from the peer libraries (scripts/gen-reference).
# Debian's OpenSubdivConfig.cmake names static archives the package does not ship, so the
# shared library is found directly.
find_library(OSD_CPU osdCPU REQUIRED)
find_path(OSD_INCLUDE opensubdiv/far/topologyRefiner.h REQUIRED)
add_executable(osd_reference osd_reference.cpp)
target_include_directories(osd_reference PRIVATE ${OSD_INCLUDE})
target_link_libraries(osd_reference PRIVATE facet_io ${OSD_CPU})
