# CLI black-box tests: the built `railimpact` executable on request files of tests/cases.
# run_cli.sh checks exit status and which stream carries what; test_api_cli (a cmocka
# program) checks that stdout parses and is byte-identical to ri_api_predict's output.
if(TARGET railimpact_cli AND RI_TESTS)
  set(_ri_cli_sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_cli.sh)
  set(_ri_cases ${CMAKE_CURRENT_SOURCE_DIR}/cases)
  foreach(_case fig7_80kmh flat_step_up profile_fig7)
    add_test(NAME cli_predict_${_case}
             COMMAND sh ${_ri_cli_sh} $<TARGET_FILE:railimpact_cli> 0 predict
                     ${_ri_cases}/${_case}/request.json)
  endforeach()
  foreach(_case invalid_missing_speed invalid_nan_literal invalid_sweep_too_large)
    add_test(NAME cli_predict_${_case}
             COMMAND sh ${_ri_cli_sh} $<TARGET_FILE:railimpact_cli> 2 predict
                     ${_ri_cases}/${_case}/request.json)
  endforeach()
  # the request on stdin ("-") gives the same contract
  add_test(NAME cli_predict_stdin
           COMMAND sh -c "sh '${_ri_cli_sh}' '$<TARGET_FILE:railimpact_cli>' 0 predict - < '${_ri_cases}/flat_no_step/request.json'")
  add_test(NAME cli_predict_missing_file
           COMMAND sh ${_ri_cli_sh} $<TARGET_FILE:railimpact_cli> 2 predict ${_ri_cases}/no-such-file.json)
  add_test(NAME cli_help COMMAND sh ${_ri_cli_sh} $<TARGET_FILE:railimpact_cli> 0 --help)
  add_test(NAME cli_version COMMAND sh ${_ri_cli_sh} $<TARGET_FILE:railimpact_cli> 0 --version)
  add_test(NAME cli_usage_error COMMAND sh ${_ri_cli_sh} $<TARGET_FILE:railimpact_cli> 2 frobnicate)
  if(TARGET test_api_cli)
    add_dependencies(test_api_cli railimpact_cli)
    target_compile_definitions(test_api_cli PRIVATE RI_CLI_PATH="$<TARGET_FILE:railimpact_cli>")
  endif()
endif()
