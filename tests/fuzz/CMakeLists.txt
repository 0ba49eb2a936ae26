# libFuzzer targets, one per parser (issue 8 item 3). Configured only with -DSURFWRAP_FUZZ=ON
# and clang; scripts/fuzz.sh does both and runs every target for a fixed time.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SURFWRAP_FUZZ=ON needs clang (libFuzzer): configure with CC=clang CXX=clang++ "
                      "or run scripts/fuzz.sh")
endif()

set(SURFWRAP_FUZZ_SANITIZERS address,undefined)
# -Wshadow=local is GCC-only; clang would warn about it on every file. UB checks are built
# recoverable so the runtime decides: UBSAN_OPTIONS=halt_on_error=1 (scripts/fuzz.sh's
# default) makes the first UB a crash with its input saved; halt_on_error=0 (fuzz.sh -k)
# logs every distinct UB site and keeps fuzzing past it.
set(_fuzz_flags -fno-omit-frame-pointer -fsanitize-recover=undefined -g -Wno-unknown-warning-option)

# The readers use nothing from the painter layer, and the painter uses C++20 features clang
# 14 lacks (lambdas capturing structured bindings): fuzz builds drop it from io's link
# interface instead of failing to build it. Turn this on once the painter builds with clang.
option(SURFWRAP_FUZZ_WITH_PAINTER "Link the painter layer into the fuzz targets" OFF)
if(NOT SURFWRAP_FUZZ_WITH_PAINTER)
  foreach(prop LINK_LIBRARIES INTERFACE_LINK_LIBRARIES)
    get_target_property(_libs surfwrap_io ${prop})
    if(_libs)
      list(REMOVE_ITEM _libs surfwrap_painter)
      set_property(TARGET surfwrap_io PROPERTY ${prop} ${_libs})
    endif()
  endforeach()
endif()

# The parsers live in the libraries: instrument them for coverage (fuzzer-no-link) and the
# sanitizers, and make anything linking them pull in the sanitizer runtimes.
foreach(lib surfwrap_core surfwrap_io)
  get_target_property(_type ${lib} TYPE)
  if(NOT _type STREQUAL "INTERFACE_LIBRARY")
    target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link,${SURFWRAP_FUZZ_SANITIZERS} ${_fuzz_flags})
    target_link_options(${lib} INTERFACE -fsanitize=${SURFWRAP_FUZZ_SANITIZERS})
  endif()
endforeach()

file(GLOB _fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
set(SURFWRAP_FUZZ_TARGETS "")
foreach(src ${_fuzz_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE surfwrap_io)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,${SURFWRAP_FUZZ_SANITIZERS} ${_fuzz_flags})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,${SURFWRAP_FUZZ_SANITIZERS})
  surfwrap_warnings(${name})
  list(APPEND SURFWRAP_FUZZ_TARGETS ${name})
  # Replays the committed seed corpus once (no mutation): a quick regression check that
  # every seed still parses or is rejected cleanly. Label "fuzz".
  string(REPLACE "fuzz_" "" _corpus ${name})
  set(_dir ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${_corpus})
  if(EXISTS ${_dir})
    add_test(NAME ${name}_corpus COMMAND ${name} -runs=0 ${_dir})
    set_tests_properties(${name}_corpus PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endforeach()

add_custom_target(surfwrap_fuzzers DEPENDS ${SURFWRAP_FUZZ_TARGETS})
# scripts/fuzz.sh reads the list of targets from here.
file(WRITE ${CMAKE_BINARY_DIR}/fuzz_targets.txt "")
foreach(t ${SURFWRAP_FUZZ_TARGETS})
  file(APPEND ${CMAKE_BINARY_DIR}/fuzz_targets.txt "${t}\n")
endforeach()
