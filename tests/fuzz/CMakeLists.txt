# libFuzzer targets (clang; INTERCEPT_BUILD_FUZZERS=ON, normally together with
# INTERCEPT_SANITIZE=address;undefined: scripts/fuzz.sh). Every intercept target
# is then compiled with -fsanitize=fuzzer-no-link (cmake/InterceptHelpers.cmake);
# the fuzz executables link libFuzzer's main with -fsanitize=fuzzer.
# Each also runs as a short ctest (label fuzz): its committed seeds plus a
# fixed-seed batch of mutations, so the suite notices a target that breaks.

set(fuzz_seeds "${CMAKE_CURRENT_SOURCE_DIR}/seeds")
set(fuzz_dicts "${CMAKE_CURRENT_SOURCE_DIR}/dict")

# intercept_add_fuzzer(<name> [DICT file] LIBS ...): tests/fuzz/<name>.cpp -> bin/<name>.
function(intercept_add_fuzzer name)
  cmake_parse_arguments(ARG "" "DICT" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  intercept_target_warnings(${name})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set(seed_dir "${fuzz_seeds}/${name}")
  set(dict_args "")
  if(ARG_DICT)
    set(dict_args "-dict=${fuzz_dicts}/${ARG_DICT}")
  endif()
  # -runs counts mutations after the seeds; -seed fixes them; empty corpus dir: the empty input.
  file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/${name}_ctest_corpus")
  add_test(NAME fuzz.${name}
           COMMAND ${name} -runs=300 -seed=1 -max_len=4096 ${dict_args}
                   "${CMAKE_CURRENT_BINARY_DIR}/${name}_ctest_corpus" "${seed_dir}")
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz)
endfunction()

intercept_add_fuzzer(fuzz_track_reader DICT track.dict LIBS intercept::estimation)
intercept_add_fuzzer(fuzz_detection_config DICT detection_config.dict LIBS intercept::detection)
intercept_add_fuzzer(fuzz_estimator_stream LIBS intercept::estimation)
if(INTERCEPT_BUILD_TOOLS)
  intercept_add_fuzzer(fuzz_pcd_detect DICT pcd.dict LIBS intercept::detection intercept_cli)
  intercept_add_fuzzer(fuzz_cli_args DICT cli.dict LIBS intercept::detection intercept_cli)
endif()
