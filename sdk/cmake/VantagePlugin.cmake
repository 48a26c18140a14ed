# vantage_add_relation_plugin(NAME SOURCES src... [TESTS test...])
#
# Builds the relation plugin NAME as a loadable module (libvantage_NAME.so) exporting the
# relations that its sources register with VANTAGE_EXPORT_RELATIONS, and, when TESTS are
# given, a Catch2 test program that links the same sources with the unit-test harness.
# Works in the Vantage tree and against an installed SDK (find_package(vantage)).
function(vantage_add_relation_plugin NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;TESTS" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "vantage_add_relation_plugin(${NAME}): SOURCES is required")
  endif()
  if(TARGET vantage::sdk)
    set(_sdk vantage::sdk)
  else()
    message(FATAL_ERROR "vantage_add_relation_plugin(${NAME}): no vantage::sdk target (find_package(vantage) first)")
  endif()

  add_library(${NAME}_objects OBJECT ${ARG_SOURCES})
  target_link_libraries(${NAME}_objects PUBLIC ${_sdk})
  set_target_properties(${NAME}_objects PROPERTIES POSITION_INDEPENDENT_CODE ON
                                                   CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  if(COMMAND vantage_set_warnings)
    vantage_set_warnings(${NAME}_objects)
  endif()

  add_library(${NAME} MODULE $<TARGET_OBJECTS:${NAME}_objects>)
  target_link_libraries(${NAME} PRIVATE ${_sdk})
  set_target_properties(${NAME} PROPERTIES OUTPUT_NAME vantage_${NAME} CXX_VISIBILITY_PRESET hidden)
  if(DEFINED VANTAGE_PLUGIN_OUTPUT_DIR)
    set_target_properties(${NAME} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${VANTAGE_PLUGIN_OUTPUT_DIR})
  endif()

  if(ARG_TESTS AND TARGET vantage::testing)
    add_executable(${NAME}_test ${ARG_TESTS} $<TARGET_OBJECTS:${NAME}_objects>)
    target_link_libraries(${NAME}_test PRIVATE vantage::testing vantage::catch_main)
    # The contract test (VANTAGE_RELATION_CONTRACT_TEST) loads the built module itself.
    target_compile_definitions(${NAME}_test PRIVATE VANTAGE_PLUGIN_LIBRARY="$<TARGET_FILE:${NAME}>")
    add_dependencies(${NAME}_test ${NAME})
    if(COMMAND vantage_set_warnings)
      vantage_set_warnings(${NAME}_test)
    endif()
    if(COMMAND catch_discover_tests)
      # --warn NoTests: a test name that CTest splits (a ";" in it) must fail, not pass empty.
      catch_discover_tests(${NAME}_test TEST_PREFIX "${NAME}: " EXTRA_ARGS --warn NoTests)
    else()
      add_test(NAME ${NAME}_test COMMAND ${NAME}_test)
    endif()
  endif()
endfunction()
