# Helpers shared by the module CMakeLists. No global flags: everything is per target.

# Instrumentation for every intercept target (called by intercept_target_warnings, so every
# library, executable and test gets it): INTERCEPT_SANITIZE (e.g. "address;undefined") adds
# -fsanitize=... with frame pointers, -O2, line tables and UBSan aborting on the first report
# (with clang, UBSan skips third-party headers: cmake/sanitizer-ignorelist.txt);
# INTERCEPT_BUILD_FUZZERS adds libFuzzer's coverage instrumentation (-fsanitize=fuzzer-no-link;
# the fuzz executables link -fsanitize=fuzzer themselves, tests/fuzz). Both empty/OFF (the
# default, the Release build): nothing is added. The link options are PUBLIC so anything
# linking an instrumented static library (the installed package's consumer too) gets the runtime.
set(intercept_sanitizer_ignorelist "${CMAKE_CURRENT_LIST_DIR}/sanitizer-ignorelist.txt")
function(intercept_target_instrumentation target)
  if(INTERCEPT_SANITIZE)
    list(JOIN INTERCEPT_SANITIZE "," sanitizers)
    # After the build type's flags: -O2 because Eigen's and Ceres' templates need the inliner
    # (at -O1 the Monte-Carlo tests ran ~30x slower than Release); line tables are all the
    # sanitizers' stack traces need and build much faster than full debug information.
    target_compile_options(${target} PRIVATE -fsanitize=${sanitizers} -fno-omit-frame-pointer
                                             -O2 -gline-tables-only)
    if("undefined" IN_LIST INTERCEPT_SANITIZE)
      target_compile_options(${target} PRIVATE -fno-sanitize-recover=undefined)
      if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
        # UBSan for intercept's code, not third-party headers (why: the list's comment).
        target_compile_options(${target} PRIVATE
          -fsanitize-ignorelist=${intercept_sanitizer_ignorelist})
      endif()
    endif()
    target_link_options(${target} PUBLIC -fsanitize=${sanitizers})
  endif()
  if(INTERCEPT_BUILD_FUZZERS)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      message(FATAL_ERROR "INTERCEPT_BUILD_FUZZERS needs clang (libFuzzer), got ${CMAKE_CXX_COMPILER_ID}")
    endif()
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# Warnings for intercept's own targets; -Werror only when we are the top-level project.
function(intercept_target_warnings target)
  intercept_target_instrumentation(${target})
  if(NOT PROJECT_IS_TOP_LEVEL)
    return()
  endif()
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow)
  if(INTERCEPT_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# A library module: intercept_<name>, alias intercept::<name>, headers in include/, exported.
function(intercept_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES" ${ARGN})
  add_library(intercept_${name} ${ARG_SOURCES})
  add_library(intercept::${name} ALIAS intercept_${name})
  set_target_properties(intercept_${name} PROPERTIES EXPORT_NAME ${name}
                                                     POSITION_INDEPENDENT_CODE ON)
  target_compile_features(intercept_${name} PUBLIC cxx_std_20)
  target_include_directories(intercept_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  intercept_target_warnings(intercept_${name})
  install(TARGETS intercept_${name} EXPORT InterceptTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
