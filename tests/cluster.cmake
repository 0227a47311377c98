# tests/cluster.cmake — the Redis Streams engine on a real local cluster
# (tests/cluster/test_cluster.c; inventories: test_cluster_inventory.c): scripts/cluster.sh starts redis-server, three replicas and
# HAProxy on loopback ports in a temporary directory. Needs hiredis (the daemon built with the
# Redis engine) and libcurl; skips (exit 77) where redis-server or haproxy is not installed.
if(RI_TESTS AND CMOCKA_FOUND AND TARGET railimpactd AND HIREDIS_FOUND)
  find_package(CURL)
  if(NOT CURL_FOUND)
    message(WARNING "libcurl not found: the cluster tests are not built")
    return()
  endif()
  # http_harness.c is compiled in again here (tests/http.cmake is included after this file)
  add_library(ri_cluster_harness STATIC ${CMAKE_CURRENT_SOURCE_DIR}/cluster/cluster_harness.c
                                        ${CMAKE_CURRENT_SOURCE_DIR}/http/http_harness.c
                                        ${CMAKE_CURRENT_SOURCE_DIR}/http/http_receiver.c)
  target_link_libraries(ri_cluster_harness PUBLIC CURL::libcurl PkgConfig::JANSSON
                                                  PkgConfig::HIREDIS PkgConfig::MHD
                                                  PkgConfig::LIBCRYPTO Threads::Threads
                                           PRIVATE ri_warnings)
  target_compile_definitions(ri_cluster_harness PRIVATE _XOPEN_SOURCE=700
      RID_DAEMON_PATH="$<TARGET_FILE:railimpactd>"
      RI_CLUSTER_SH="${CMAKE_SOURCE_DIR}/scripts/cluster.sh")
  target_include_directories(ri_cluster_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cluster
                                                       ${CMAKE_CURRENT_SOURCE_DIR}/http)
  add_executable(test_cluster ${CMAKE_CURRENT_SOURCE_DIR}/cluster/test_cluster.c)
  target_link_libraries(test_cluster PRIVATE ri_cluster_harness PkgConfig::CMOCKA ri_warnings)
  target_compile_definitions(test_cluster PRIVATE _XOPEN_SOURCE=700
                             RI_TEST_DATA_DIR="${RI_TEST_DATA_DIR}")
  if(RI_TEST_HOOKS)
    target_compile_definitions(test_cluster PRIVATE RID_TEST_HOOKS=1)
  endif()
  add_dependencies(test_cluster railimpactd)
  add_test(NAME test_cluster COMMAND test_cluster)
  set_tests_properties(test_cluster PROPERTIES TIMEOUT 300 LABELS "cluster;http"
                                               SKIP_RETURN_CODE 77)
  # inventories on the cluster (tests/cluster/test_cluster_inventory.c): their own cluster
  add_executable(test_cluster_inventory
                 ${CMAKE_CURRENT_SOURCE_DIR}/cluster/test_cluster_inventory.c)
  target_link_libraries(test_cluster_inventory PRIVATE ri_cluster_harness PkgConfig::CMOCKA
                                                       ri_warnings)
  target_compile_definitions(test_cluster_inventory PRIVATE _XOPEN_SOURCE=700
                             RI_EXAMPLES_DIR="${CMAKE_SOURCE_DIR}/examples")
  add_dependencies(test_cluster_inventory railimpactd)
  add_test(NAME test_cluster_inventory COMMAND test_cluster_inventory)
  set_tests_properties(test_cluster_inventory PROPERTIES TIMEOUT 400 LABELS "cluster;http"
                                                         SKIP_RETURN_CODE 77)
endif()
