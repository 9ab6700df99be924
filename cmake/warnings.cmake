# Project-wide warning and sanitizer flags, applied through one interface target.
add_library(forklift_options INTERFACE)
target_compile_options(forklift_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Wnull-dereference
  -Wimplicit-fallthrough)
if(FORKLIFT_WERROR)
  target_compile_options(forklift_options INTERFACE -Werror)
endif()
if(FORKLIFT_SANITIZE)
  target_compile_options(forklift_options INTERFACE -fsanitize=${FORKLIFT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(forklift_options INTERFACE -fsanitize=${FORKLIFT_SANITIZE})
  # UBSan's vptr check (the dynamic type behind every polymorphic member access) doubled the
  # code generation of each file holding CLI11 or nlohmann-json (44 s -> 21 s for one command
  # file, with -g1): the ASan build was a quarter of CI. The code has one dynamic_cast and no
  # static downcasts, and ASan still catches a call through a freed object.
  if(FORKLIFT_SANITIZE MATCHES "undefined")
    target_compile_options(forklift_options INTERFACE -fno-sanitize=vptr)
    target_link_options(forklift_options INTERFACE -fno-sanitize=vptr)
  endif()
  # GCC 12's -Wmaybe-uninitialized reports std::regex and std::function internals under the
  # sanitizers' instrumentation (false positives, GCC bug 105562 and relatives); the release
  # build keeps the warning as an error.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(forklift_options INTERFACE -Wno-maybe-uninitialized)
  endif()
endif()
target_include_directories(forklift_options INTERFACE ${PROJECT_BINARY_DIR}/generated)

# forklift_layer(NAME DIR ...): one static library per layer, sources globbed from its folder so
# adding a file needs no edit here. Sources in sub-folders named like the layer's parts are included.
function(forklift_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS;INCLUDE_DIRS" ${ARGN})
  add_library(${name} STATIC ${L_SOURCES})
  target_include_directories(${name} PUBLIC ${L_INCLUDE_DIRS})
  target_link_libraries(${name} PUBLIC forklift_options ${L_PUBLIC_LIBS} PRIVATE ${L_PRIVATE_LIBS})
endfunction()
