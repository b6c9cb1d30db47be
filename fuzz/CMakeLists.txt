# Fuzz targets of the readers (docs/ARCHITECTURE.md, "Hostile input"). Each target is one
# LLVMFuzzerTestOneInput in targets/. With CASCADE_FUZZ (clang, `make fuzz`) they link against
# libFuzzer under ASan and UBSan; otherwise each links against replay_main.cc, and CTest replays
# its seed corpus and the regression inputs, then mutates them for a few seconds.
set(CASCADE_FUZZ_TARGETS frame_folder mesh models_info bop_scene template_db pyramid_db config
    results_csv inspection_tree edgelet_codebook)
set(CASCADE_FUZZ_DEPS cascade_io cascade_templatedb cascade_pyramid cascade_options cascade_eval
    cascade_render cascade_chamfer cascade_edgelets)

add_executable(fuzz_seeds seeds.cc)
target_link_libraries(fuzz_seeds PRIVATE ${CASCADE_FUZZ_DEPS})
target_include_directories(fuzz_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(fuzz_seeds PRIVATE CASCADE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_custom_target(fuzz_all)
add_dependencies(fuzz_all fuzz_seeds)
foreach(target ${CASCADE_FUZZ_TARGETS})
  if(CASCADE_FUZZ)
    add_executable(fuzz_${target} targets/${target}.cc)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${target} targets/${target}.cc replay_main.cc)
  endif()
  target_link_libraries(fuzz_${target} PRIVATE ${CASCADE_FUZZ_DEPS})
  add_dependencies(fuzz_all fuzz_${target})
endforeach()

if(CASCADE_BUILD_TESTS AND NOT CASCADE_FUZZ)
  set(corpus ${PROJECT_BINARY_DIR}/fuzz_corpus)
  add_test(NAME fuzz_seeds COMMAND fuzz_seeds ${corpus})
  set_tests_properties(fuzz_seeds PROPERTIES FIXTURES_SETUP fuzz_corpus)
  foreach(target ${CASCADE_FUZZ_TARGETS})
    set(inputs ${corpus}/${target})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
    endif()
    add_test(NAME fuzz_${target} COMMAND fuzz_${target} --seconds 3 --seed 1 ${inputs})
    set_tests_properties(fuzz_${target} PROPERTIES FIXTURES_REQUIRED fuzz_corpus
                         ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 120)
  endforeach()
endif()
