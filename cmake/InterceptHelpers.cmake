# Helpers shared by the module CMakeLists. No global flags: everything is per target.

# Warnings for intercept's own targets; -Werror only when we are the top-level project.
function(intercept_target_warnings target)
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
