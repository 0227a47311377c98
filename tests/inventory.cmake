# Inventory (issue 8): the CLI black-box test on the example network of examples/inventory.
# (The library tests are tests/unit/test_inventory.c; the benchmark tests/bench/bench_inventory.c.)
if(TARGET railimpact_cli AND RI_TESTS)
  add_test(NAME cli_inventory
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_inventory.sh
                   $<TARGET_FILE:railimpact_cli> ${CMAKE_SOURCE_DIR}/examples/inventory)
endif()
