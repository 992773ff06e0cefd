# The OpenCL C sources, embedded into the core library at build time.
set(FFLIGHT_KERNEL_SOURCES
    layout=${CMAKE_CURRENT_SOURCE_DIR}/layout.h
    lighting=${CMAKE_CURRENT_SOURCE_DIR}/lighting.cl)
set(embedded ${CMAKE_CURRENT_BINARY_DIR}/embedded_kernels.cpp)
set(deps)
foreach(pair IN LISTS FFLIGHT_KERNEL_SOURCES)
  string(REPLACE "=" ";" parts "${pair}")
  list(GET parts 1 path)
  list(APPEND deps ${path})
endforeach()
string(REPLACE ";" "|" inputs_escaped "${FFLIGHT_KERNEL_SOURCES}")
add_custom_command(
  OUTPUT ${embedded}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${embedded} -DNAMESPACE=fflight::kernel_sources
          "-DINPUTS=${inputs_escaped}" -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${deps} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Embedding OpenCL kernels"
  VERBATIM)
add_library(fflight_kernels OBJECT ${embedded})
set_target_properties(fflight_kernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
# layout.h is shared between the kernels and the host code that packs their arguments.
add_library(fflight_kernel_layout INTERFACE)
target_include_directories(fflight_kernel_layout INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
